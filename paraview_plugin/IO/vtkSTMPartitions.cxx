// The reading side of a `.pstm` partitioned dataset: see vtkSTMPartitions.h and
// docs/format.md, "Partitioned datasets".
#include "vtkSTMPartitions.h"

#include "vtkCellArray.h"
#include "vtkCellData.h"
#include "vtkCommand.h"
#include "vtkDataArraySelection.h"
#include "vtkDataSetAttributes.h"
#include "vtkExecutive.h"
#include "vtkFieldData.h"
#include "vtkIdList.h"
#include "vtkIdTypeArray.h"
#include "vtkIntArray.h"
#include "vtkNew.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkSTMReader.h"
#include "vtkUnsignedCharArray.h"
#include "vtkUnstructuredGrid.h"

#include <stm.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

namespace stm_parts
{
const char* const GlobalIdsName = "stm_global_point_ids";
const char* const GlobalCellIdsName = "stm_global_cell_ids";

std::string Index::PathOf(size_t part) const
{
  if (this->Directory.empty())
    return this->Parts[part].Path;
  return this->Directory + (this->Directory.back() == '/' ? "" : "/") + this->Parts[part].Path;
}

static bool ParseCount(const std::string& s, uint64_t& v)
{
  if (s.empty() || s.size() > 19 || s.find_first_not_of("0123456789") != std::string::npos)
    return false;
  v = std::strtoull(s.c_str(), nullptr, 10);
  return true;
}

bool ParseIndex(const std::string& path, Index& index, std::string& why)
{
  index = Index();
  index.File = path;
  const size_t slash = path.find_last_of('/');
  index.Directory = slash == std::string::npos ? "" : path.substr(0, slash == 0 ? 1 : slash);
  std::ifstream in(path, std::ios::binary);
  if (!in)
  {
    why = "cannot open the index (" + std::string(std::strerror(errno)) + ")";
    return false;
  }
  std::string line;
  int lineNo = 0, state = 0; // 0: want pstm, 1: want parts, 2: part records
  uint64_t expected = 0;
  while (std::getline(in, line))
  {
    lineNo++;
    if (!line.empty() && line.back() == '\r')
      line.pop_back();
    if (line.empty() || line[0] == '#')
      continue;
    const std::string where = "line " + std::to_string(lineNo) + ": ";
    const size_t sp = line.find(' ');
    const std::string key = line.substr(0, sp);
    const std::string rest = sp == std::string::npos ? "" : line.substr(sp + 1);
    if (state == 0)
    {
      uint64_t v = 0;
      if (key != "pstm" || !ParseCount(rest, v))
      {
        why = where + "the first record must be \"pstm <version>\", not \"" + line.substr(0, 60) +
          "\" (not a .pstm index)";
        return false;
      }
      if (v != 1)
      {
        why = where + "index version " + rest + " is not supported (this reader reads version 1)";
        return false;
      }
      index.Version = 1;
      state = 1;
    }
    else if (state == 1)
    {
      if (key != "parts" || !ParseCount(rest, expected) || expected < 1 || expected > 65536)
      {
        why = where + "expected \"parts <n>\" with 1 <= n <= 65536, not \"" + line.substr(0, 60) +
          "\"";
        return false;
      }
      state = 2;
    }
    else
    {
      if (key != "part")
      {
        why = where + "expected a \"part <points> <cells> <path>\" record, not \"" +
          line.substr(0, 60) + "\"";
        return false;
      }
      if (index.Parts.size() == expected)
      {
        why = where + "more part records than the " + std::to_string(expected) +
          " that \"parts\" announces";
        return false;
      }
      const size_t a = rest.find(' ');
      const size_t b = a == std::string::npos ? a : rest.find(' ', a + 1);
      PartRecord r;
      if (b == std::string::npos || !ParseCount(rest.substr(0, a), r.Points) ||
        !ParseCount(rest.substr(a + 1, b - a - 1), r.Cells) || b + 1 >= rest.size())
      {
        why = where + "expected \"part <points> <cells> <path>\", not \"" + line.substr(0, 60) +
          "\"";
        return false;
      }
      r.Path = rest.substr(b + 1);
      if (r.Path[0] == '/')
      {
        why = where + "part " + std::to_string(index.Parts.size()) + " has the absolute path " +
          r.Path + "; a part's path is relative to the directory of the index";
        return false;
      }
      if (r.Path.size() >= 5 && r.Path.compare(r.Path.size() - 5, 5, ".pstm") == 0)
      {
        why = where + "part " + std::to_string(index.Parts.size()) + " (" + r.Path +
          ") is an index; a part must be a .stm file";
        return false;
      }
      if (r.Points == 0)
      {
        why = where + "part " + std::to_string(index.Parts.size()) + " (" + r.Path +
          ") has 0 points";
        return false;
      }
      index.Parts.push_back(r);
    }
  }
  if (state == 0)
  {
    why = "the index is empty: no \"pstm <version>\" record";
    return false;
  }
  if (state == 1)
  {
    why = "no \"parts <n>\" record";
    return false;
  }
  if (index.Parts.size() != expected)
  {
    why = "\"parts " + std::to_string(expected) + "\" but " + std::to_string(index.Parts.size()) +
      " part records";
    return false;
  }
  return true;
}

Assignment Assign(const Index& index, int pieces, int piece)
{
  Assignment as;
  const int P = static_cast<int>(index.Parts.size());
  if (pieces <= 1)
  {
    as.First = 0;
    as.Count = P;
    return as;
  }
  if (P < pieces)
  {
    // Rank r reads part floor(r P / R), split among the ranks mapped to it.
    const long long R = pieces;
    const int part = static_cast<int>(static_cast<long long>(piece) * P / R);
    int r0 = piece, r1 = piece + 1;
    while (r0 > 0 && static_cast<int>(static_cast<long long>(r0 - 1) * P / R) == part)
      r0--;
    while (r1 < pieces && static_cast<int>(static_cast<long long>(r1) * P / R) == part)
      r1++;
    as.First = part;
    as.Count = 1;
    as.SubPiece = piece - r0;
    as.SubPieces = r1 - r0;
    return as;
  }
  // Contiguous runs balanced by the cells of the index (a point cloud: its points),
  // each rank at least one part: boundary r is the prefix nearest r/R of the total.
  std::vector<double> cum(static_cast<size_t>(P) + 1, 0.0);
  for (int k = 0; k < P; k++)
  {
    const PartRecord& r = index.Parts[k];
    cum[k + 1] = cum[k] + static_cast<double>(r.Cells ? r.Cells : r.Points);
  }
  std::vector<int> bound(static_cast<size_t>(pieces) + 1, 0);
  bound[pieces] = P;
  for (int r = 1; r < pieces; r++)
  {
    const double target = cum[P] * r / pieces;
    const int lo = bound[r - 1] + 1, hi = P - (pieces - r);
    int best = lo;
    for (int k = lo; k <= hi; k++)
      if (std::abs(cum[k] - target) < std::abs(cum[best] - target))
        best = k;
    bound[r] = best;
  }
  as.First = bound[piece];
  as.Count = bound[piece + 1] - bound[piece];
  return as;
}

std::string ArraySignature(stm_decoder* decoder)
{
  std::ostringstream s;
  const uint32_t n = stm_decoder_num_arrays(decoder);
  for (uint32_t i = 0; i < n; i++)
  {
    stm_array_info info;
    if (stm_decoder_array_info(decoder, i, &info) != STM_OK)
    {
      s << "(array " << i << " unreadable)\n";
      continue;
    }
    s << (info.association == STM_CELL_DATA ? "cell " : "point ") << (info.name ? info.name : "")
      << " " << stm_dtype_name(info.dtype) << " x" << info.components << "\n";
  }
  return s.str();
}
}

namespace
{
// Collects the errors and warnings of a part's reader (and its executive), so that they
// are reported once, by the reader of the index, naming the index and the part.
class Catcher : public vtkCommand
{
public:
  static Catcher* New() { return new Catcher; }
  void Execute(vtkObject*, unsigned long event, void* data) override
  {
    // "ERROR: In FILE, line N\nvtkSTMReader (0x...): the message\n\n": the message.
    std::string m = data ? static_cast<const char*>(data) : "";
    const size_t p = m.find("): ");
    if (p != std::string::npos)
      m = m.substr(p + 3);
    while (!m.empty() && (m.back() == '\n' || m.back() == ' '))
      m.pop_back();
    if (event == vtkCommand::ErrorEvent)
    {
      // The executive's "returned failure for request" adds nothing to the reader's own.
      if (m.find("returned failure for request") == std::string::npos || this->Errors.empty())
        this->Errors.push_back(m);
    }
    else
      this->Warnings.push_back(m);
  }
  std::string Take()
  {
    std::string s;
    for (const std::string& e : this->Errors)
      s += (s.empty() ? "" : "; ") + e;
    this->Errors.clear();
    return s.empty() ? "it failed (no message)" : s;
  }
  std::vector<std::string> Errors, Warnings;
};

// An open decoder for one part, for probes (times, arrays, global ids): no cells are
// decoded and no segment read.
struct Probe
{
  stm_decoder* Dec = nullptr;
  ~Probe() { stm_decoder_free(this->Dec); }
  bool Open(const std::string& path, std::string& why)
  {
    stm_status st = stm_decoder_create(&this->Dec, nullptr);
    if (st == STM_OK)
      st = stm_decoder_open_file(this->Dec, path.c_str());
    if (st != STM_OK)
    {
      why = std::string(stm_status_string(st)) + (this->Dec ? " (" : "") +
        (this->Dec ? stm_decoder_error_detail(this->Dec) : "") + (this->Dec ? ")" : "");
      return false;
    }
    return true;
  }
  int FindArray(const char* name) const
  {
    const uint32_t n = stm_decoder_num_arrays(this->Dec);
    for (uint32_t i = 0; i < n; i++)
    {
      stm_array_info info;
      if (stm_decoder_array_info(this->Dec, i, &info) == STM_OK && info.name &&
        info.association == STM_POINT_DATA && std::strcmp(info.name, name) == 0)
        return static_cast<int>(i);
    }
    return -1;
  }
};

const char* const Structure[] = { "GlobalPointIds", "GlobalCellIds", "vtkGhostType",
  "stm_global_point_ids", "stm_global_cell_ids" };

// A new array of like's type, name and components, with `tuples` tuples.
vtkSmartPointer<vtkDataArray> NewLike(vtkDataArray* like, vtkIdType tuples)
{
  vtkSmartPointer<vtkDataArray> out;
  out.TakeReference(like->NewInstance());
  out->SetName(like->GetName());
  out->SetNumberOfComponents(like->GetNumberOfComponents());
  out->SetNumberOfTuples(tuples);
  return out;
}

// out[dst[i]] = from[src[i]] for every i: tuple bytes copied when both arrays have the
// same type and VTK's standard layout (a VTK InsertTuples goes value by value through
// virtual calls: most of a 1M-point step), else InsertTuples.
void CopyTuples(vtkDataArray* out, vtkIdList* dst, vtkIdList* src, vtkDataArray* from)
{
  const vtkIdType n = dst->GetNumberOfIds();
  if (out->GetDataType() != from->GetDataType() || !out->HasStandardMemoryLayout() ||
    !from->HasStandardMemoryLayout() || out->GetNumberOfComponents() != from->GetNumberOfComponents())
  {
    out->InsertTuples(dst, src, from);
    return;
  }
  const size_t bytes =
    static_cast<size_t>(out->GetNumberOfComponents()) * static_cast<size_t>(out->GetDataTypeSize());
  unsigned char* o = static_cast<unsigned char*>(out->GetVoidPointer(0));
  const unsigned char* f = static_cast<const unsigned char*>(from->GetVoidPointer(0));
  const vtkIdType* d = dst->GetPointer(0);
  const vtkIdType* s = src->GetPointer(0);
  for (vtkIdType i = 0; i < n; i++)
    std::memcpy(o + static_cast<size_t>(d[i]) * bytes, f + static_cast<size_t>(s[i]) * bytes, bytes);
}

bool IsStructure(const char* name)
{
  if (!name)
    return true;
  for (const char* s : Structure)
    if (std::strcmp(s, name) == 0)
      return true;
  return false;
}
}

//------------------------------------------------------------------------------
vtkSTMPartitionedData::vtkSTMPartitionedData() = default;
vtkSTMPartitionedData::~vtkSTMPartitionedData() = default;

uint64_t vtkSTMPartitionedData::GetTotalPoints() const
{
  uint64_t n = 0;
  for (const stm_parts::PartRecord& r : this->Idx.Parts)
    n += r.Points;
  return n;
}

bool vtkSTMPartitionedData::Open(const char* indexPath, std::string& why)
{
  if (!stm_parts::ParseIndex(indexPath, this->Idx, why))
    return false;
  this->Readers.assign(this->Idx.Parts.size(), nullptr);
  this->LastRequest.assign(this->Idx.Parts.size(), { { -1, -1, -1 } });
  // Part 0 is the reference for the frames, times and arrays of every part.
  Probe p;
  const std::string path = this->Idx.PathOf(0);
  if (!p.Open(path, why))
  {
    why = "part 0 (" + path + ") does not open: " + why;
    return false;
  }
  const uint64_t frames = stm_decoder_num_frames(p.Dec);
  if (frames == 0)
  {
    why = "part 0 (" + path + ") holds no complete frame";
    return false;
  }
  this->Times.assign(frames, 0.0);
  stm_status st = stm_decoder_get_times(p.Dec, this->Times.data());
  if (st != STM_OK)
  {
    why = "part 0 (" + path + "): cannot read its times: " + stm_status_string(st);
    return false;
  }
  this->Signature = stm_parts::ArraySignature(p.Dec);
  this->PointNames.clear();
  this->CellNames.clear();
  this->GlobalIds = false;
  const uint32_t n = stm_decoder_num_arrays(p.Dec);
  for (uint32_t i = 0; i < n; i++)
  {
    stm_array_info info;
    if (stm_decoder_array_info(p.Dec, i, &info) != STM_OK || !info.name)
      continue;
    if (info.association == STM_POINT_DATA && std::strcmp(info.name, stm_parts::GlobalIdsName) == 0)
    {
      this->GlobalIds = true;
      continue;
    }
    if (info.association == STM_CELL_DATA && std::strcmp(info.name, stm_parts::GlobalCellIdsName) == 0)
      continue; // the cells' global ids (the writer's), given as GlobalCellIds
    (info.association == STM_CELL_DATA ? this->CellNames : this->PointNames).push_back(info.name);
  }
  return true;
}

bool vtkSTMPartitionedData::OpenPart(int part, std::string& why)
{
  if (this->Readers[part])
    return true;
  const std::string path = this->Idx.PathOf(part);
  const std::string name = "part " + std::to_string(part) + " (" + path + ")";
  vtkSmartPointer<vtkSTMReader> r = vtkSmartPointer<vtkSTMReader>::New();
  vtkNew<Catcher> catcher;
  r->AddObserver(vtkCommand::ErrorEvent, catcher);
  r->AddObserver(vtkCommand::WarningEvent, catcher);
  r->GetExecutive()->AddObserver(vtkCommand::ErrorEvent, catcher);
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe)
    {
      why = name + " is missing (" + std::strerror(errno) + ")";
      return false;
    }
  }
  r->SetFileName(path.c_str());
  r->UpdateInformation();
  if (!catcher->Errors.empty() || r->GetNumberOfFrames() == 0)
  {
    why = name + " does not open: " + catcher->Take();
    return false;
  }
  const stm_parts::PartRecord& rec = this->Idx.Parts[part];
  if (static_cast<uint64_t>(r->GetNumberOfVertices()) != rec.Points ||
    static_cast<uint64_t>(r->GetNumberOfFileCells()) != rec.Cells)
  {
    why = name + " has " + std::to_string(r->GetNumberOfVertices()) + " points and " +
      std::to_string(r->GetNumberOfFileCells()) + " cells where the index records " +
      std::to_string(rec.Points) + " and " + std::to_string(rec.Cells);
    return false;
  }
  const std::vector<double>& t = r->GetTimes();
  if (t.size() != this->Times.size())
  {
    why = name + " has " + std::to_string(t.size()) + " frames where part 0 has " +
      std::to_string(this->Times.size()) + "; every part must have the same frames";
    return false;
  }
  for (size_t i = 0; i < t.size(); i++)
    if (t[i] != this->Times[i])
    {
      std::ostringstream s;
      s << name << ": frame " << i << " is at time " << t[i] << " where part 0 has "
        << this->Times[i] << "; every part must have the same times";
      why = s.str();
      return false;
    }
  if (r->GetArraySignature() != this->Signature)
  {
    why = name + " does not have the arrays of part 0 (every part must have the same names, "
                 "associations, dtypes and components): it has [" +
      r->GetArraySignature() + "], part 0 [" + this->Signature + "]";
    std::replace(why.begin(), why.end(), '\n', ';');
    return false;
  }
  r->RemoveAllObservers();
  r->GetExecutive()->RemoveAllObservers();
  this->Readers[part] = r;
  return true;
}

void vtkSTMPartitionedData::GroupCounts(vtkIdType& decoded, vtkIdType& skipped) const
{
  decoded = skipped = 0;
  for (const auto& r : this->Readers)
    if (r)
    {
      decoded += r->GetDecodedGroups();
      skipped += r->GetSkippedGroups();
    }
}

// dup[i] = 1 for the ids mine[i] (sorted) that one of the parts 0 .. first-1 holds:
// their static stm_global_point_ids are read (one array chunk each), no frame decoded.
bool vtkSTMPartitionedData::LowerPartIds(
  int first, const std::vector<vtkIdType>& mine, std::vector<char>& dup, std::string& why)
{
  dup.assign(mine.size(), 0);
  for (int k = 0; k < first; k++)
  {
    const std::string path = this->Idx.PathOf(k);
    Probe p;
    if (!p.Open(path, why))
    {
      why = "part " + std::to_string(k) + " (" + path + ") does not open: " + why;
      return false;
    }
    const int a = p.FindArray(stm_parts::GlobalIdsName);
    if (a < 0)
    {
      why = "part " + std::to_string(k) + " (" + path + ") has no " + stm_parts::GlobalIdsName +
        " where part 0 has it";
      return false;
    }
    std::vector<int64_t> ids(stm_decoder_num_vertices(p.Dec));
    stm_status st = stm_decoder_read_array(p.Dec, static_cast<uint32_t>(a), 0, 1, ids.data());
    if (st != STM_OK)
    {
      why = "part " + std::to_string(k) + " (" + path + "): cannot read its " +
        stm_parts::GlobalIdsName + ": " + stm_status_string(st) + " (" +
        stm_decoder_error_detail(p.Dec) + ")";
      return false;
    }
    for (int64_t id : ids)
    {
      auto it = std::lower_bound(mine.begin(), mine.end(), static_cast<vtkIdType>(id));
      if (it != mine.end() && *it == id)
        dup[it - mine.begin()] = 1;
    }
  }
  return true;
}

bool vtkSTMPartitionedData::Read(double time, int pieces, int piece, int ghosts,
  vtkDataArraySelection* pointSel, vtkDataArraySelection* cellSel, int threads,
  vtkUnstructuredGrid* output, std::string& why, std::vector<std::string>& warnings)
{
  const stm_parts::Assignment as = stm_parts::Assign(this->Idx, pieces, piece);
  const bool split = as.SubPieces > 1;
  const int innerGhosts = split ? ghosts : 0;
  // Said once per piece request (ParaView asks for a ghost level at every update of
  // a parallel run), not at every time step.
  const std::array<int, 3> key = { { pieces, piece, ghosts } };
  if (pieces > 1 && ghosts > 0 && key != this->WarnedGhosts)
    warnings.push_back("ghost cells across the boundaries of parts are not provided (" +
      std::to_string(ghosts) + " ghost level" + (ghosts > 1 ? "s" : "") +
      " asked for): only ghost cells inside a part split among ranks are given");
  if (pieces > 1 && ghosts > 0)
    this->WarnedGhosts = key;

  // Point and cell offsets of every part (concatenation order), from the index.
  std::vector<vtkIdType> pointOffset(this->Idx.Parts.size() + 1, 0),
    cellOffset(this->Idx.Parts.size() + 1, 0);
  for (size_t k = 0; k < this->Idx.Parts.size(); k++)
  {
    const stm_parts::PartRecord& r = this->Idx.Parts[k];
    pointOffset[k + 1] = pointOffset[k] + static_cast<vtkIdType>(r.Points);
    cellOffset[k + 1] = cellOffset[k] + static_cast<vtkIdType>(r.Cells ? r.Cells : r.Points);
  }

  struct Src
  {
    int Part;
    vtkSmartPointer<vtkUnstructuredGrid> Grid;
    std::vector<vtkIdType> Gid;
    vtkUnsignedCharArray* PointGhost = nullptr; // the part reader's, when split
  };
  std::vector<Src> srcs;
  for (int k = as.First; k < as.First + as.Count; k++)
  {
    if (!this->OpenPart(k, why))
      return false;
    vtkSTMReader* r = this->Readers[k];
    r->SetDecoderThreads(threads);
    // The part reader decodes what the index's reader is asked for, and the global ids.
    for (int i = 0; i < r->GetNumberOfPointArrays(); i++)
    {
      const char* n = r->GetPointArrayName(i);
      r->SetPointArrayStatus(n,
        std::strcmp(n, stm_parts::GlobalIdsName) == 0 || pointSel->ArrayIsEnabled(n));
    }
    for (int i = 0; i < r->GetNumberOfCellArrays(); i++)
    {
      const char* n = r->GetCellArrayName(i);
      r->SetCellArrayStatus(n,
        std::strcmp(n, stm_parts::GlobalCellIdsName) == 0 || cellSel->ArrayIsEnabled(n));
    }
    vtkNew<Catcher> catcher;
    r->AddObserver(vtkCommand::ErrorEvent, catcher);
    r->AddObserver(vtkCommand::WarningEvent, catcher);
    r->GetExecutive()->AddObserver(vtkCommand::ErrorEvent, catcher);
    // A part reader asked for fewer ghost levels than its output holds would not
    // execute again (VTK keeps data with more ghosts): it is told the request changed.
    const int request[3] = { split ? as.SubPiece : 0, split ? as.SubPieces : 1, innerGhosts };
    if (!std::equal(request, request + 3, this->LastRequest[k].begin()))
    {
      r->Modified();
      std::copy(request, request + 3, this->LastRequest[k].begin());
    }
    const int ok = r->UpdateTimeStep(time, request[0], request[1], request[2]);
    r->RemoveAllObservers();
    r->GetExecutive()->RemoveAllObservers();
    const std::string name = "part " + std::to_string(k) + " (" + this->Idx.PathOf(k) + ")";
    for (const std::string& w : catcher->Warnings)
      warnings.push_back(name + ": " + w);
    if (!ok || !catcher->Errors.empty())
    {
      why = name + ": " + catcher->Take();
      return false;
    }
    Src s;
    s.Part = k;
    s.Grid = vtkSmartPointer<vtkUnstructuredGrid>::New();
    s.Grid->ShallowCopy(r->GetOutput());
    vtkPointData* pd = s.Grid->GetPointData();
    s.PointGhost = split ? vtkUnsignedCharArray::SafeDownCast(pd->GetArray("vtkGhostType")) : nullptr;
    vtkDataArray* gids = this->GlobalIds ? pd->GetArray(stm_parts::GlobalIdsName) : nullptr;
    if (this->GlobalIds && (!gids || gids->GetNumberOfTuples() != s.Grid->GetNumberOfPoints()))
    {
      why = name + " has no " + stm_parts::GlobalIdsName + " array where part 0 has it";
      return false;
    }
    srcs.push_back(std::move(s));
  }

  // The structure of the merge, from the cache when the request and the parts' cells
  // are those of the last time step (MergeCache).
  MergeCache& mc = this->Merge;
  bool reuse = mc.Key == key && mc.Parts.size() == srcs.size();
  for (size_t i = 0; reuse && i < srcs.size(); i++)
    reuse = mc.Parts[i] == srcs[i].Part && mc.CellsOf[i] == srcs[i].Grid->GetCells() &&
      mc.PointsOf[i] == srcs[i].Grid->GetNumberOfPoints() &&
      mc.CellsCount[i] == srcs[i].Grid->GetNumberOfCells();
  if (!reuse)
  {
    // Global ids of every source point: stored, or the concatenation's.
    for (Src& s : srcs)
    {
      vtkPointData* pd = s.Grid->GetPointData();
      const vtkIdType np = s.Grid->GetNumberOfPoints();
      vtkIdTypeArray* local = split ? vtkIdTypeArray::SafeDownCast(pd->GetGlobalIds()) : nullptr;
      vtkDataArray* gids = this->GlobalIds ? pd->GetArray(stm_parts::GlobalIdsName) : nullptr;
      s.Gid.resize(static_cast<size_t>(np));
      for (vtkIdType i = 0; i < np; i++)
      {
        const vtkIdType l = local ? local->GetValue(i) : i;
        s.Gid[i] = gids ? static_cast<vtkIdType>(gids->GetComponent(i, 0)) : pointOffset[s.Part] + l;
      }
    }

    // Points merged by global id, in increasing id, the copy of the lowest part kept
    // (without global ids every id is distinct: the parts are concatenated).
    struct Ref
    {
      vtkIdType Gid;
      int Src;
      vtkIdType Local;
    };
    std::vector<Ref> refs;
    for (size_t s = 0; s < srcs.size(); s++)
      for (size_t i = 0; i < srcs[s].Gid.size(); i++)
        refs.push_back({ srcs[s].Gid[i], static_cast<int>(s), static_cast<vtkIdType>(i) });
    std::sort(refs.begin(), refs.end(), [](const Ref& a, const Ref& b) {
      return a.Gid < b.Gid || (a.Gid == b.Gid && a.Src < b.Src);
    });
    std::vector<std::vector<vtkIdType>> outOf(srcs.size());
    for (size_t s = 0; s < srcs.size(); s++)
      outOf[s].assign(srcs[s].Gid.size(), -1);
    std::vector<Ref> kept;
    for (const Ref& r : refs)
    {
      if (kept.empty() || kept.back().Gid != r.Gid)
        kept.push_back(r);
      outOf[r.Src][r.Local] = static_cast<vtkIdType>(kept.size()) - 1;
    }
    mc = MergeCache();
    mc.NumPoints = static_cast<vtkIdType>(kept.size());
    for (const Src& s : srcs)
    {
      mc.Parts.push_back(s.Part);
      mc.CellsOf.push_back(s.Grid->GetCells());
      mc.PointsOf.push_back(s.Grid->GetNumberOfPoints());
      mc.CellsCount.push_back(s.Grid->GetNumberOfCells());
      mc.Dst.push_back(vtkSmartPointer<vtkIdList>::New());
      mc.Src.push_back(vtkSmartPointer<vtkIdList>::New());
    }
    for (vtkIdType j = 0; j < mc.NumPoints; j++)
    {
      mc.Dst[kept[j].Src]->InsertNextId(j);
      mc.Src[kept[j].Src]->InsertNextId(kept[j].Local);
    }
    // Points: double if any part's are.
    mc.PointType = VTK_FLOAT;
    for (const Src& s : srcs)
      if (s.Grid->GetPoints() && s.Grid->GetPoints()->GetDataType() == VTK_DOUBLE)
        mc.PointType = VTK_DOUBLE;

    // Cells in part order, their points renumbered.
    vtkNew<vtkIdTypeArray> offsets, conn;
    mc.CellIds = vtkSmartPointer<vtkIdTypeArray>::New();
    mc.Types = vtkSmartPointer<vtkUnsignedCharArray>::New();
    mc.CellGhosts = vtkSmartPointer<vtkUnsignedCharArray>::New();
    offsets->InsertNextValue(0);
    mc.CellIds->SetName("GlobalCellIds");
    mc.CellGhosts->SetName(vtkDataSetAttributes::GhostArrayName());
    for (size_t s = 0; s < srcs.size(); s++)
    {
      vtkUnstructuredGrid* g = srcs[s].Grid;
      const vtkIdType nc = g->GetNumberOfCells();
      vtkIdTypeArray* localCells =
        split ? vtkIdTypeArray::SafeDownCast(g->GetCellData()->GetGlobalIds()) : nullptr;
      vtkUnsignedCharArray* cg =
        split ? vtkUnsignedCharArray::SafeDownCast(g->GetCellData()->GetArray("vtkGhostType")) : nullptr;
      // The cells' global ids as the writer stored them (docs/format.md), when the part
      // has them; else the part's cell offset in the index plus the cell's id in the part.
      vtkDataArray* stored = g->GetCellData()->GetArray(stm_parts::GlobalCellIdsName);
      vtkCellArray* cells = g->GetCells();
      vtkNew<vtkIdList> pts;
      for (vtkIdType c = 0; c < nc; c++)
      {
        cells->GetCellAtId(c, pts);
        for (vtkIdType j = 0; j < pts->GetNumberOfIds(); j++)
          conn->InsertNextValue(outOf[s][pts->GetId(j)]);
        offsets->InsertNextValue(conn->GetNumberOfTuples());
        mc.Types->InsertNextValue(static_cast<unsigned char>(g->GetCellType(c)));
        const vtkIdType local = localCells ? localCells->GetValue(c) : c;
        // (A part reader's cell arrays are already its piece's, in its cells' order.)
        mc.CellIds->InsertNextValue(stored && c < stored->GetNumberOfTuples()
            ? static_cast<vtkIdType>(stored->GetTuple1(c))
            : cellOffset[srcs[s].Part] + local);
        mc.CellGhosts->InsertNextValue(cg ? cg->GetValue(c) : 0);
      }
    }
    mc.Cells = vtkSmartPointer<vtkCellArray>::New();
    mc.Cells->SetData(offsets, conn);

    // Global point ids: the stored ones (or the concatenation's).
    mc.PointIds = vtkSmartPointer<vtkIdTypeArray>::New();
    mc.PointIds->SetName("GlobalPointIds");
    mc.PointIds->SetNumberOfTuples(mc.NumPoints);
    std::vector<vtkIdType> mine(static_cast<size_t>(mc.NumPoints));
    for (vtkIdType j = 0; j < mc.NumPoints; j++)
      mine[j] = kept[j].Gid;
    std::copy(mine.begin(), mine.end(), mc.PointIds->GetPointer(0));

    if (pieces > 1)
    {
      // DUPLICATEPOINT on a point that a lower part holds too (read from those parts'
      // static global ids, once per request), or that another rank of a split part owns.
      if (this->GlobalIds && as.First > 0 &&
        !(this->DupPieces == pieces && this->DupPiece == piece && this->DupGhosts == ghosts))
      {
        std::vector<char> dup;
        if (!this->LowerPartIds(as.First, mine, dup, why))
        {
          this->Merge = MergeCache();
          return false;
        }
        this->DupIds.clear();
        for (size_t j = 0; j < mine.size(); j++)
          if (dup[j])
            this->DupIds.push_back(mine[j]);
        this->DupPieces = pieces;
        this->DupPiece = piece;
        this->DupGhosts = ghosts;
      }
      const bool lower = this->GlobalIds && as.First > 0;
      mc.PointGhosts = vtkSmartPointer<vtkUnsignedCharArray>::New();
      mc.PointGhosts->SetName(vtkDataSetAttributes::GhostArrayName());
      mc.PointGhosts->SetNumberOfTuples(mc.NumPoints);
      for (vtkIdType j = 0; j < mc.NumPoints; j++)
      {
        const Src& s = srcs[kept[j].Src];
        bool d = s.PointGhost && s.PointGhost->GetValue(kept[j].Local) != 0;
        if (!d && lower)
          d = std::binary_search(this->DupIds.begin(), this->DupIds.end(), mine[j]);
        mc.PointGhosts->SetValue(
          j, d ? static_cast<unsigned char>(vtkDataSetAttributes::DUPLICATEPOINT) : 0);
      }
    }
    mc.Key = key;
  }
  const vtkIdType numOut = mc.NumPoints;

  // This time step: the kept copies' points, then the arrays.
  vtkNew<vtkPoints> points;
  points->SetDataType(mc.PointType);
  points->SetNumberOfPoints(numOut);
  for (size_t s = 0; s < srcs.size(); s++)
    if (mc.Dst[s]->GetNumberOfIds() > 0)
      CopyTuples(points->GetData(), mc.Dst[s], mc.Src[s], srcs[s].Grid->GetPoints()->GetData());
  output->SetPoints(points);
  output->SetCells(mc.Types, mc.Cells);

  // Point arrays (part 0's names) at the kept copies, cell arrays in part order.
  vtkPointData* opd = output->GetPointData();
  vtkPointData* pd0 = srcs[0].Grid->GetPointData();
  for (int a = 0; a < pd0->GetNumberOfArrays(); a++)
  {
    vtkDataArray* src0 = pd0->GetArray(a);
    if (!src0 || IsStructure(src0->GetName()))
      continue;
    vtkSmartPointer<vtkDataArray> out = NewLike(src0, numOut);
    for (size_t k = 0; k < srcs.size(); k++)
    {
      if (mc.Dst[k]->GetNumberOfIds() == 0)
        continue;
      vtkDataArray* from = srcs[k].Grid->GetPointData()->GetArray(src0->GetName());
      if (!from || from->GetNumberOfComponents() != src0->GetNumberOfComponents())
      {
        why = "part " + std::to_string(srcs[k].Part) + " has no point array " +
          src0->GetName() + " like part " + std::to_string(srcs[0].Part) + "'s";
        return false;
      }
      CopyTuples(out, mc.Dst[k], mc.Src[k], from);
    }
    opd->AddArray(out);
  }
  vtkCellData* ocd = output->GetCellData();
  vtkCellData* cd0 = srcs[0].Grid->GetCellData();
  for (int a = 0; a < cd0->GetNumberOfArrays(); a++)
  {
    vtkDataArray* src0 = cd0->GetArray(a);
    if (!src0 || IsStructure(src0->GetName()))
      continue;
    vtkSmartPointer<vtkDataArray> out = NewLike(src0, mc.CellIds->GetNumberOfTuples());
    vtkIdType j = 0;
    for (const Src& s : srcs)
    {
      vtkDataArray* from = s.Grid->GetCellData()->GetArray(src0->GetName());
      const vtkIdType nc = s.Grid->GetNumberOfCells();
      if (!from || from->GetNumberOfComponents() != src0->GetNumberOfComponents() ||
        from->GetNumberOfTuples() < nc)
      {
        why = "part " + std::to_string(s.Part) + " has no cell array " + src0->GetName() +
          " like part " + std::to_string(srcs[0].Part) + "'s";
        return false;
      }
      if (nc > 0)
        out->InsertTuples(j, nc, 0, from);
      j += nc;
    }
    ocd->AddArray(out);
  }
  opd->SetActiveScalars("stm_group");

  // Global ids and ghost flags (the request's, from the cache).
  opd->SetGlobalIds(mc.PointIds);
  ocd->SetGlobalIds(mc.CellIds);
  if (pieces > 1)
  {
    opd->AddArray(mc.PointGhosts);
    if (ghosts > 0)
      ocd->AddArray(mc.CellGhosts);
  }

  // Field data: part First's (its segment and recorded figures), and where the piece is.
  vtkFieldData* fd = output->GetFieldData();
  fd->ShallowCopy(srcs[0].Grid->GetFieldData());
  auto addInt = [fd](const char* n, int v) {
    vtkNew<vtkIntArray> a;
    a->SetName(n);
    a->SetNumberOfTuples(1);
    a->SetValue(0, v);
    fd->AddArray(a);
  };
  addInt("stm_num_parts", static_cast<int>(this->Idx.Parts.size()));
  addInt("stm_first_part", as.First);
  addInt("stm_parts_read", as.Count);
  return true;
}
