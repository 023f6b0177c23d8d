// vtkSTMReader: a temporal vtkUnstructuredGrid from a libstm (.stm) file.
// Follows the habits of VTK's vtkNetCDFUGRIDReader (TIME_STEPS in RequestInformation,
// UPDATE_TIME_STEP honoured in RequestData) and caches what does not change with time
// as vtkOpenFOAMReader's CacheMesh does.
#include "vtkSTMReader.h"
#include "vtkSTMPartitions.h"

#include "vtkAlgorithm.h"
#include "vtkCellArray.h"
#include "vtkCellData.h"
#include "vtkDataSetAttributes.h"
#include "vtkCellType.h"
#include "vtkCommand.h"
#include "vtkDataArraySelection.h"
#include "vtkDoubleArray.h"
#include "vtkFieldData.h"
#include "vtkFloatArray.h"
#include "vtkIdList.h"
#include "vtkIdTypeArray.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkIntArray.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkSmartPointer.h"
#include "vtkStreamingDemandDrivenPipeline.h"
#include "vtkTypeFloat32Array.h"
#include "vtkTypeFloat64Array.h"
#include "vtkTypeInt16Array.h"
#include "vtkTypeInt32Array.h"
#include "vtkTypeInt64Array.h"
#include "vtkTypeInt8Array.h"
#include "vtkTypeUInt16Array.h"
#include "vtkTypeUInt32Array.h"
#include "vtkTypeUInt64Array.h"
#include "vtkTypeUInt8Array.h"
#include "vtkUnsignedCharArray.h"
#include "vtkUnsignedIntArray.h"
#include "vtkUnstructuredGrid.h"

#include <stm.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

vtkStandardNewMacro(vtkSTMReader);

struct vtkSTMReader::Internals
{
  // A .pstm index: its parts, each read by its own vtkSTMReader (vtkSTMPartitions.h);
  // everything below is then unused.
  std::unique_ptr<vtkSTMPartitionedData> Parts;
  stm_decoder* Decoder = nullptr;
  bool Truncated = false;
  uint32_t NumVertices = 0;
  unsigned Precision = 32; // stm_decoder_input_precision
  std::vector<double> Times;
  // The whole file's recorded figures (stm_decoder_stats), read at the first
  // RequestData; the current segment's (stm_decoder_segment_stats) with its labels.
  bool HaveFileStats = false;
  stm_error_stats FileStats{};
  stm_error_stats SegmentStats{};
  // Cells, shared by every output.
  vtkSmartPointer<vtkCellArray> Cells;
  vtkSmartPointer<vtkUnsignedCharArray> CellTypes;
  // Group labels and facts of one segment, shared by the outputs of that segment.
  vtkSmartPointer<vtkUnsignedIntArray> Labels;
  int64_t LabelsSegment = -1;
  uint32_t SegmentCase = 0;
  uint32_t SegmentGroups = 0;

  // The arrays of the file (format 1.3), in the file's order.  A static array is
  // decoded once (Full) and, under pieces, gathered once per share (Piece).
  struct Array
  {
    uint32_t Index = 0;
    std::string Name;
    stm_association Association = STM_POINT_DATA;
    stm_dtype DType = STM_DTYPE_FLOAT32;
    uint32_t Components = 1;
    bool Static = false;
    uint64_t Tuples = 0;
    int StatsState = 0; // 0 not read yet, 1 read, -1 could not be read
    stm_array_stats Stats{};
    vtkSmartPointer<vtkDataArray> Full, Piece;
    int PieceGeneration = -1;
  };
  std::vector<Array> Arrays;
  int ShareGeneration = 0; // bumped whenever the share changes
  // The share whose points the decoder was told to decode (stm_decoder_set_vertex_subset);
  // -1: none (every vertex).
  int SubsetGeneration = -1;

  // The share of a piece of a parallel run (issue 16): a disjoint part of the cells,
  // the points they use, and the ghost cells asked for; computed once per request
  // (pieces, piece, ghost levels) from frame 0 and reused at every time step.
  struct Share
  {
    int Pieces = 0, Piece = -1, Ghosts = -1;
    std::vector<vtkIdType> Points; // the global id of every local point
    vtkSmartPointer<vtkCellArray> Cells;
    vtkSmartPointer<vtkUnsignedCharArray> CellTypes;
    vtkSmartPointer<vtkIdTypeArray> PointIds, CellIds;
    vtkSmartPointer<vtkUnsignedCharArray> PointGhosts, CellGhosts;
  } Piece;

  void Close()
  {
    this->Parts.reset();
    stm_decoder_free(this->Decoder);
    this->Decoder = nullptr;
    this->Truncated = false;
    this->NumVertices = 0;
    this->Precision = 32;
    this->HaveFileStats = false;
    this->Times.clear();
    this->Cells = nullptr;
    this->CellTypes = nullptr;
    this->Labels = nullptr;
    this->LabelsSegment = -1;
    this->Piece = Share();
    this->Arrays.clear();
    this->ShareGeneration++;
    this->SubsetGeneration = -1;
  }

  bool MakeShare(int pieces, int piece, int ghosts, std::string& why);

  // The frame whose time is nearest to t (ties go to the earlier frame).
  vtkIdType NearestFrame(double t) const
  {
    auto it = std::lower_bound(this->Times.begin(), this->Times.end(), t);
    if (it == this->Times.begin())
      return 0;
    if (it == this->Times.end())
      return static_cast<vtkIdType>(this->Times.size()) - 1;
    vtkIdType hi = static_cast<vtkIdType>(it - this->Times.begin());
    return (t - this->Times[hi - 1] <= this->Times[hi] - t) ? hi - 1 : hi;
  }
};

//------------------------------------------------------------------------------
vtkSTMReader::vtkSTMReader()
  : PointDataArraySelection(vtkDataArraySelection::New())
  , CellDataArraySelection(vtkDataArraySelection::New())
  , Internal(new Internals)
{
  this->SetNumberOfInputPorts(0);
  // A changed selection re-executes the reader (the file stays open).
  this->PointDataArraySelection->AddObserver(
    vtkCommand::ModifiedEvent, this, &vtkSTMReader::Modified);
  this->CellDataArraySelection->AddObserver(
    vtkCommand::ModifiedEvent, this, &vtkSTMReader::Modified);
}

//------------------------------------------------------------------------------
vtkSTMReader::~vtkSTMReader()
{
  this->Internal->Close();
  delete this->Internal;
  delete[] this->FileName;
  this->PointDataArraySelection->RemoveAllObservers();
  this->CellDataArraySelection->RemoveAllObservers();
  this->PointDataArraySelection->Delete();
  this->CellDataArraySelection->Delete();
}

//------------------------------------------------------------------------------
int vtkSTMReader::GetNumberOfPointArrays()
{
  return this->PointDataArraySelection->GetNumberOfArrays();
}

const char* vtkSTMReader::GetPointArrayName(int index)
{
  return this->PointDataArraySelection->GetArrayName(index);
}

int vtkSTMReader::GetPointArrayStatus(const char* name)
{
  return this->PointDataArraySelection->ArrayIsEnabled(name);
}

void vtkSTMReader::SetPointArrayStatus(const char* name, int status)
{
  this->PointDataArraySelection->SetArraySetting(name, status);
}

int vtkSTMReader::GetNumberOfCellArrays()
{
  return this->CellDataArraySelection->GetNumberOfArrays();
}

const char* vtkSTMReader::GetCellArrayName(int index)
{
  return this->CellDataArraySelection->GetArrayName(index);
}

int vtkSTMReader::GetCellArrayStatus(const char* name)
{
  return this->CellDataArraySelection->ArrayIsEnabled(name);
}

void vtkSTMReader::SetCellArrayStatus(const char* name, int status)
{
  this->CellDataArraySelection->SetArraySetting(name, status);
}

//------------------------------------------------------------------------------
void vtkSTMReader::SetFileName(const char* name)
{
  if ((name == nullptr && this->FileName == nullptr) ||
    (name && this->FileName && std::strcmp(name, this->FileName) == 0))
  {
    return;
  }
  delete[] this->FileName;
  this->FileName = nullptr;
  if (name)
  {
    this->FileName = new char[std::strlen(name) + 1];
    std::strcpy(this->FileName, name);
  }
  // A new file: drop the decoder and every cache; RequestInformation reopens.
  this->Internal->Close();
  this->CurrentFrame = -1;
  this->Modified();
}

//------------------------------------------------------------------------------
// A .pstm index is known by its extension (any case).
static bool IsIndexName(const char* name)
{
  const size_t n = name ? std::strlen(name) : 0;
  if (n < 5)
    return false;
  std::string ext(name + n - 5);
  for (char& c : ext)
    c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".pstm";
}

int vtkSTMReader::CanReadFile(const char* name)
{
  if (!name)
    return 0;
  // A .pstm file is ours whatever its first record: opening it says what is wrong.
  if (IsIndexName(name))
  {
    FILE* f = std::fopen(name, "rb");
    if (f)
      std::fclose(f);
    return f ? 1 : 0;
  }
  FILE* f = std::fopen(name, "rb");
  if (!f)
    return 0;
  unsigned char head[STM_PROBE_BYTES];
  size_t got = std::fread(head, 1, sizeof head, f);
  std::fclose(f);
  // A .stm stream of a newer format version is still ours: opening it says why it
  // cannot be read.
  const stm_status st = stm_probe(head, got, nullptr);
  return st == STM_OK || st == STM_ERROR_UNSUPPORTED;
}

vtkIdType vtkSTMReader::GetNumberOfFrames() const
{
  return static_cast<vtkIdType>(this->Internal->Times.size());
}

vtkIdType vtkSTMReader::GetNumberOfVertices() const
{
  if (this->Internal->Parts)
    return static_cast<vtkIdType>(this->Internal->Parts->GetTotalPoints());
  return static_cast<vtkIdType>(this->Internal->NumVertices);
}

vtkIdType vtkSTMReader::GetNumberOfFileCells() const
{
  const Internals& in = *this->Internal;
  if (in.Parts)
  {
    vtkIdType n = 0;
    for (const stm_parts::PartRecord& r : in.Parts->GetIndex().Parts)
      n += static_cast<vtkIdType>(r.Cells);
    return n;
  }
  return in.Decoder ? static_cast<vtkIdType>(stm_decoder_num_cells(in.Decoder)) : 0;
}

int vtkSTMReader::GetIsPartitioned() const
{
  return this->Internal->Parts ? 1 : 0;
}

int vtkSTMReader::GetNumberOfParts() const
{
  return this->Internal->Parts ? static_cast<int>(this->Internal->Parts->GetIndex().Parts.size())
                               : 0;
}

const std::vector<double>& vtkSTMReader::GetTimes() const
{
  return this->Internal->Times;
}

std::string vtkSTMReader::GetArraySignature() const
{
  return this->Internal->Decoder ? stm_parts::ArraySignature(this->Internal->Decoder) : "";
}

vtkIdType vtkSTMReader::GetNumberOfSegments() const
{
  return this->Internal->Decoder
    ? static_cast<vtkIdType>(stm_decoder_num_segments(this->Internal->Decoder))
    : 0;
}

bool vtkSTMReader::GetIsTruncated() const
{
  return this->Internal->Truncated;
}

int vtkSTMReader::GetInputPrecision() const
{
  return static_cast<int>(this->Internal->Precision);
}

//------------------------------------------------------------------------------
// Recursive coordinate bisection: the cells ids[lo, hi) are split at the proportion
// of their pieces along the longest axis of their centroids' box (ties by cell id, so
// that every rank computes the same split), until each part is one piece.  Piece
// sizes differ by at most one cell per level.
static void Bisect(std::vector<vtkIdType>& ids, size_t lo, size_t hi, int first, int count,
  const std::vector<double>& centroid, std::vector<int>& pieceOf)
{
  if (count <= 1 || hi - lo == 0)
  {
    for (size_t i = lo; i < hi; i++)
      pieceOf[ids[i]] = first;
    return;
  }
  double bmin[3] = { 1e308, 1e308, 1e308 }, bmax[3] = { -1e308, -1e308, -1e308 };
  for (size_t i = lo; i < hi; i++)
    for (int k = 0; k < 3; k++)
    {
      bmin[k] = std::min(bmin[k], centroid[3 * ids[i] + k]);
      bmax[k] = std::max(bmax[k], centroid[3 * ids[i] + k]);
    }
  int axis = 0;
  for (int k = 1; k < 3; k++)
    if (bmax[k] - bmin[k] > bmax[axis] - bmin[axis])
      axis = k;
  const int left = count / 2;
  const size_t mid = lo + static_cast<size_t>((static_cast<unsigned long long>(hi - lo) * left) / count);
  std::nth_element(ids.begin() + lo, ids.begin() + mid, ids.begin() + hi,
    [&](vtkIdType a, vtkIdType b) {
      const double ca = centroid[3 * a + axis], cb = centroid[3 * b + axis];
      return ca < cb || (ca == cb && a < b);
    });
  Bisect(ids, lo, mid, first, left, centroid, pieceOf);
  Bisect(ids, mid, hi, first + left, count - left, centroid, pieceOf);
}

bool vtkSTMReader::Internals::MakeShare(int pieces, int piece, int ghosts, std::string& why)
{
  Share& sh = this->Piece;
  if (sh.Pieces == pieces && sh.Piece == piece && sh.Ghosts == ghosts)
    return true;
  sh = Share();
  this->ShareGeneration++;
  const vtkIdType numCells = this->Cells->GetNumberOfCells();
  const vtkIdType numPoints = static_cast<vtkIdType>(this->NumVertices);
  // Frame 0 gives the centroids: every rank reads the same frame, so every rank
  // computes the same partition without talking to the others.
  std::vector<double> xyz(3 * static_cast<size_t>(numPoints));
  stm_status st = stm_decoder_read_frames_f64(this->Decoder, 0, 1, xyz.data());
  if (st != STM_OK)
  {
    why = std::string("cannot decode frame 0 to split the cells: ") + stm_status_string(st) +
      " (" + stm_decoder_error_detail(this->Decoder) + ")";
    return false;
  }
  std::vector<double> centroid(3 * static_cast<size_t>(numCells), 0.0);
  std::vector<vtkIdType> start(static_cast<size_t>(numPoints) + 1, 0); // point -> cells (CSR)
  vtkNew<vtkIdList> scratch;
  for (vtkIdType c = 0; c < numCells; c++)
  {
    vtkIdType n;
    const vtkIdType* pts;
    this->Cells->GetCellAtId(c, n, pts, scratch);
    for (vtkIdType j = 0; j < n; j++)
    {
      for (int k = 0; k < 3; k++)
        centroid[3 * c + k] += xyz[3 * pts[j] + k] / static_cast<double>(n);
      start[pts[j] + 1]++;
    }
  }
  for (vtkIdType v = 0; v < numPoints; v++)
    start[v + 1] += start[v];
  std::vector<vtkIdType> cellsOf(static_cast<size_t>(start[numPoints]));
  {
    std::vector<vtkIdType> fill(start.begin(), start.end() - 1);
    for (vtkIdType c = 0; c < numCells; c++)
    {
      vtkIdType n;
      const vtkIdType* pts;
      this->Cells->GetCellAtId(c, n, pts, scratch);
      for (vtkIdType j = 0; j < n; j++)
        cellsOf[fill[pts[j]]++] = c;
    }
  }
  std::vector<vtkIdType> ids(static_cast<size_t>(numCells));
  for (vtkIdType c = 0; c < numCells; c++)
    ids[c] = c;
  std::vector<int> pieceOf(static_cast<size_t>(numCells), 0);
  Bisect(ids, 0, ids.size(), 0, pieces, centroid, pieceOf);

  // The share: own cells (level 0), then ghost levels 1..ghosts grown through shared
  // points; each in increasing cell id.
  std::vector<int> level(static_cast<size_t>(numCells), -1);
  std::vector<vtkIdType> local;
  for (vtkIdType c = 0; c < numCells; c++)
    if (pieceOf[c] == piece)
    {
      level[c] = 0;
      local.push_back(c);
    }
  size_t frontier = 0;
  for (int g = 1; g <= ghosts; g++)
  {
    std::vector<vtkIdType> next;
    const size_t end = local.size();
    for (size_t i = frontier; i < end; i++)
    {
      vtkIdType n;
      const vtkIdType* pts;
      this->Cells->GetCellAtId(local[i], n, pts, scratch);
      for (vtkIdType j = 0; j < n; j++)
        for (vtkIdType k = start[pts[j]]; k < start[pts[j] + 1]; k++)
          if (level[cellsOf[k]] < 0)
          {
            level[cellsOf[k]] = g;
            next.push_back(cellsOf[k]);
          }
    }
    std::sort(next.begin(), next.end());
    frontier = end;
    local.insert(local.end(), next.begin(), next.end());
  }

  // Local points in order of first use; a point belongs to the lowest piece of the
  // cells that use it, and is a duplicate on every other piece.
  std::vector<vtkIdType> localOf(static_cast<size_t>(numPoints), -1);
  vtkNew<vtkIdTypeArray> offsets, conn;
  offsets->SetNumberOfTuples(static_cast<vtkIdType>(local.size()) + 1);
  offsets->SetValue(0, 0);
  sh.CellTypes = vtkSmartPointer<vtkUnsignedCharArray>::New();
  sh.CellTypes->SetNumberOfTuples(static_cast<vtkIdType>(local.size()));
  sh.CellIds = vtkSmartPointer<vtkIdTypeArray>::New();
  sh.CellIds->SetName("GlobalCellIds");
  sh.CellIds->SetNumberOfTuples(static_cast<vtkIdType>(local.size()));
  sh.CellGhosts = vtkSmartPointer<vtkUnsignedCharArray>::New();
  sh.CellGhosts->SetName(vtkDataSetAttributes::GhostArrayName());
  sh.CellGhosts->SetNumberOfTuples(static_cast<vtkIdType>(local.size()));
  std::vector<vtkIdType> connectivity;
  for (size_t i = 0; i < local.size(); i++)
  {
    const vtkIdType c = local[i];
    vtkIdType n;
    const vtkIdType* pts;
    this->Cells->GetCellAtId(c, n, pts, scratch);
    for (vtkIdType j = 0; j < n; j++)
    {
      if (localOf[pts[j]] < 0)
      {
        localOf[pts[j]] = static_cast<vtkIdType>(sh.Points.size());
        sh.Points.push_back(pts[j]);
      }
      connectivity.push_back(localOf[pts[j]]);
    }
    offsets->SetValue(static_cast<vtkIdType>(i) + 1, static_cast<vtkIdType>(connectivity.size()));
    sh.CellTypes->SetValue(static_cast<vtkIdType>(i), this->CellTypes->GetValue(c));
    sh.CellIds->SetValue(static_cast<vtkIdType>(i), c);
    sh.CellGhosts->SetValue(static_cast<vtkIdType>(i),
      level[c] > 0 ? static_cast<unsigned char>(vtkDataSetAttributes::DUPLICATECELL) : 0);
  }
  conn->SetNumberOfTuples(static_cast<vtkIdType>(connectivity.size()));
  std::copy(connectivity.begin(), connectivity.end(), conn->GetPointer(0));
  sh.Cells = vtkSmartPointer<vtkCellArray>::New();
  sh.Cells->SetData(offsets, conn);
  const vtkIdType numLocal = static_cast<vtkIdType>(sh.Points.size());
  sh.PointIds = vtkSmartPointer<vtkIdTypeArray>::New();
  sh.PointIds->SetName("GlobalPointIds");
  sh.PointIds->SetNumberOfTuples(numLocal);
  sh.PointGhosts = vtkSmartPointer<vtkUnsignedCharArray>::New();
  sh.PointGhosts->SetName(vtkDataSetAttributes::GhostArrayName());
  sh.PointGhosts->SetNumberOfTuples(numLocal);
  for (vtkIdType i = 0; i < numLocal; i++)
  {
    const vtkIdType v = sh.Points[i];
    int owner = pieces;
    for (vtkIdType k = start[v]; k < start[v + 1]; k++)
      owner = std::min(owner, pieceOf[cellsOf[k]]);
    sh.PointIds->SetValue(i, v);
    sh.PointGhosts->SetValue(
      i, owner == piece ? 0 : static_cast<unsigned char>(vtkDataSetAttributes::DUPLICATEPOINT));
  }
  sh.Pieces = pieces;
  sh.Piece = piece;
  sh.Ghosts = ghosts;
  this->ShareGeneration++;
  return true;
}

//------------------------------------------------------------------------------
vtkIdType vtkSTMReader::GetDecodedGroups()
{
  if (this->Internal->Parts)
  {
    vtkIdType d, s;
    this->Internal->Parts->GroupCounts(d, s);
    return d;
  }
  uint64_t decoded = 0;
  if (this->Internal->Decoder)
    stm_decoder_group_counts(this->Internal->Decoder, &decoded, nullptr);
  return static_cast<vtkIdType>(decoded);
}

vtkIdType vtkSTMReader::GetSkippedGroups()
{
  if (this->Internal->Parts)
  {
    vtkIdType d, s;
    this->Internal->Parts->GroupCounts(d, s);
    return s;
  }
  uint64_t skipped = 0;
  if (this->Internal->Decoder)
    stm_decoder_group_counts(this->Internal->Decoder, nullptr, &skipped);
  return static_cast<vtkIdType>(skipped);
}

//------------------------------------------------------------------------------
void vtkSTMReader::SetDecoderThreads(int threads)
{
  if (threads < 1)
  {
    vtkErrorMacro("DecoderThreads must be at least 1, not " << threads);
    return;
  }
  if (threads == this->DecoderThreads)
    return;
  this->DecoderThreads = threads;
  if (this->Internal->Decoder) // the open decoder takes it at once; no reopening
    stm_decoder_set_threads(this->Internal->Decoder, static_cast<uint32_t>(threads));
  this->Modified();
}

//------------------------------------------------------------------------------
int vtkSTMReader::RequestInformation(
  vtkInformation*, vtkInformationVector**, vtkInformationVector* outputVector)
{
  Internals& in = *this->Internal;
  if (!in.Decoder && !in.Parts && this->FileName && IsIndexName(this->FileName))
  {
    // A .pstm index: parsed, and part 0 probed for the times and arrays; the parts a
    // request needs are opened by RequestData.
    std::unique_ptr<vtkSTMPartitionedData> parts(new vtkSTMPartitionedData);
    std::string why;
    if (!parts->Open(this->FileName, why))
    {
      vtkErrorMacro("Cannot read the partitioned dataset " << this->FileName << ": " << why);
      return 0;
    }
    in.Times = parts->GetTimes();
    auto publish = [](vtkDataArraySelection* sel, const std::vector<std::string>& names) {
      std::vector<const char*> p;
      for (const std::string& n : names)
        p.push_back(n.c_str());
      sel->SetArrays(p.empty() ? nullptr : p.data(), static_cast<int>(p.size()));
    };
    publish(this->PointDataArraySelection, parts->GetPointArrayNames());
    publish(this->CellDataArraySelection, parts->GetCellArrayNames());
    in.Parts = std::move(parts);
  }
  if (!in.Decoder && !in.Parts)
  {
    if (!this->FileName || !*this->FileName)
    {
      vtkErrorMacro("No file name set.");
      return 0;
    }
    stm_decoder* dec = nullptr;
    stm_status st = stm_decoder_create(&dec, nullptr);
    if (st == STM_OK)
      st = stm_decoder_set_threads(dec, static_cast<uint32_t>(this->DecoderThreads));
    if (st == STM_OK)
      st = stm_decoder_open_file(dec, this->FileName);
    if (st != STM_OK)
    {
      vtkErrorMacro("Cannot read " << this->FileName << ": " << stm_status_string(st)
                                   << (dec ? " (" : "") << (dec ? stm_decoder_error_detail(dec) : "")
                                   << (dec ? ")" : ""));
      stm_decoder_free(dec);
      return 0;
    }
    in.Decoder = dec;
    in.Truncated = stm_decoder_is_truncated(dec) != 0;
    in.NumVertices = stm_decoder_num_vertices(dec);
    in.Precision = stm_decoder_input_precision(dec) == 64 ? 64 : 32;
    const uint64_t numFrames = stm_decoder_num_frames(dec);
    if (numFrames == 0)
    {
      vtkErrorMacro("Cannot read " << this->FileName
                                   << ": the file holds no complete frame (cut short)");
      in.Close();
      return 0;
    }
    in.Times.resize(numFrames);
    st = stm_decoder_get_times(dec, in.Times.data());

    // Cells: VTK cell types and layout already, so the arrays go in unchanged.
    const size_t numCells = stm_decoder_num_cells(dec);
    const size_t connSize = stm_decoder_connectivity_size(dec);
    std::vector<uint32_t> offsets(numCells + 1), conn(connSize);
    vtkNew<vtkUnsignedCharArray> types;
    types->SetNumberOfTuples(static_cast<vtkIdType>(numCells));
    if (st == STM_OK)
      st = stm_decoder_get_cells(dec, types->GetPointer(0), offsets.data(), conn.data());
    if (st != STM_OK)
    {
      vtkErrorMacro("Cannot read " << this->FileName << ": " << stm_status_string(st) << " ("
                                   << stm_decoder_error_detail(dec) << ")");
      in.Close();
      return 0;
    }
    vtkNew<vtkIdTypeArray> vtkOffsets, vtkConn;
    if (numCells == 0)
    {
      // A point cloud: one VTK_VERTEX per point, so that ParaView shows the points.
      const vtkIdType n = static_cast<vtkIdType>(in.NumVertices);
      types->SetNumberOfTuples(n);
      types->FillValue(VTK_VERTEX);
      vtkOffsets->SetNumberOfTuples(n + 1);
      vtkConn->SetNumberOfTuples(n);
      for (vtkIdType i = 0; i <= n; i++)
        vtkOffsets->SetValue(i, i);
      for (vtkIdType i = 0; i < n; i++)
        vtkConn->SetValue(i, i);
    }
    else
    {
      vtkOffsets->SetNumberOfTuples(static_cast<vtkIdType>(numCells + 1));
      vtkConn->SetNumberOfTuples(static_cast<vtkIdType>(connSize));
      std::copy(offsets.begin(), offsets.end(), vtkOffsets->GetPointer(0));
      std::copy(conn.begin(), conn.end(), vtkConn->GetPointer(0));
    }
    in.Cells = vtkSmartPointer<vtkCellArray>::New();
    in.Cells->SetData(vtkOffsets, vtkConn);
    in.CellTypes = types;

    // The file's arrays (none before format 1.3).  The selections keep the status of
    // names they already know (a script may set them before the file is read) and
    // enable new ones; names the file does not have are removed.
    std::vector<std::string> pointNames, cellNames;
    const uint32_t numArrays = stm_decoder_num_arrays(dec);
    for (uint32_t i = 0; i < numArrays; i++)
    {
      stm_array_info info;
      st = stm_decoder_array_info(dec, i, &info);
      if (st != STM_OK)
      {
        vtkErrorMacro("Cannot read array " << i << " of " << this->FileName << ": "
                                           << stm_status_string(st) << " ("
                                           << stm_decoder_error_detail(dec) << ")");
        in.Close();
        return 0;
      }
      Internals::Array a;
      a.Index = i;
      a.Name = info.name ? info.name : "";
      a.Association = info.association;
      a.DType = info.dtype;
      a.Components = info.components;
      a.Static = (info.flags & STM_ARRAY_STATIC) != 0;
      a.Tuples = info.num_tuples;
      (a.Association == STM_CELL_DATA ? cellNames : pointNames).push_back(a.Name);
      in.Arrays.push_back(std::move(a));
    }
    auto publish = [](vtkDataArraySelection* sel, const std::vector<std::string>& names) {
      std::vector<const char*> p;
      for (const std::string& n : names)
        p.push_back(n.c_str());
      sel->SetArrays(p.empty() ? nullptr : p.data(), static_cast<int>(p.size()));
    };
    publish(this->PointDataArraySelection, pointNames);
    publish(this->CellDataArraySelection, cellNames);

    if (in.Truncated)
    {
      vtkWarningMacro(<< this->FileName << " was cut short (no index); showing its "
                      << numFrames << " complete frames.");
    }
  }

  vtkInformation* outInfo = outputVector->GetInformationObject(0);
  outInfo->Set(vtkAlgorithm::CAN_HANDLE_PIECE_REQUEST(), 1);
  outInfo->Set(vtkStreamingDemandDrivenPipeline::TIME_STEPS(), in.Times.data(),
    static_cast<int>(in.Times.size()));
  double range[2] = { in.Times.front(), in.Times.back() };
  outInfo->Set(vtkStreamingDemandDrivenPipeline::TIME_RANGE(), range, 2);
  return 1;
}

//------------------------------------------------------------------------------
static void AddIntField(vtkFieldData* fd, const char* name, int value)
{
  vtkNew<vtkIntArray> a;
  a->SetName(name);
  a->SetNumberOfTuples(1);
  a->SetValue(0, value);
  fd->AddArray(a);
}

static void AddDoubleField(vtkFieldData* fd, const char* name, double value)
{
  vtkNew<vtkDoubleArray> a;
  a->SetName(name);
  a->SetNumberOfTuples(1);
  a->SetValue(0, value);
  fd->AddArray(a);
}

// The recorded figures of one stm_error_stats as field data (prefix "STM_" for the
// file, "STM_segment_" for the segment of the frame).
static void AddStatsFields(vtkFieldData* fd, const char* prefix, const stm_error_stats& s)
{
  const std::string p(prefix);
  AddDoubleField(fd, (p + "KG_percent").c_str(), s.kg_percent);
  AddDoubleField(fd, (p + "max_error").c_str(), s.max_error);
  AddDoubleField(fd, (p + "motion_percent").c_str(), s.motion_percent);
  AddDoubleField(fd, (p + "STED").c_str(), s.sted);
  AddIntField(fd, (p + "missed_targets").c_str(), static_cast<int>(s.missed));
}

// The points `ids` of a frame of 3V values, in that order.
template <typename T>
static void GatherPoints(const std::vector<vtkIdType>& ids, const T* frame, T* out)
{
  for (size_t i = 0; i < ids.size(); i++)
    for (int k = 0; k < 3; k++)
      out[3 * i + k] = frame[3 * ids[i] + k];
}

// A new VTK array of the type that holds `dtype` exactly.
static vtkDataArray* NewArrayOf(stm_dtype dtype)
{
  switch (dtype)
  {
    case STM_DTYPE_INT8: return vtkTypeInt8Array::New();
    case STM_DTYPE_UINT8: return vtkTypeUInt8Array::New();
    case STM_DTYPE_INT16: return vtkTypeInt16Array::New();
    case STM_DTYPE_UINT16: return vtkTypeUInt16Array::New();
    case STM_DTYPE_INT32: return vtkTypeInt32Array::New();
    case STM_DTYPE_UINT32: return vtkTypeUInt32Array::New();
    case STM_DTYPE_INT64: return vtkTypeInt64Array::New();
    case STM_DTYPE_UINT64: return vtkTypeUInt64Array::New();
    case STM_DTYPE_FLOAT32: return vtkFloatArray::New();
    case STM_DTYPE_FLOAT64: return vtkDoubleArray::New();
  }
  return nullptr;
}

// The tuples `ids` of `src` (any type, standard layout) into a new array of its type.
static vtkSmartPointer<vtkDataArray> GatherTuples(vtkDataArray* src, const std::vector<vtkIdType>& ids)
{
  vtkSmartPointer<vtkDataArray> out;
  out.TakeReference(src->NewInstance());
  out->SetName(src->GetName());
  out->SetNumberOfComponents(src->GetNumberOfComponents());
  out->SetNumberOfTuples(static_cast<vtkIdType>(ids.size()));
  const size_t tuple = static_cast<size_t>(src->GetDataTypeSize()) *
    static_cast<size_t>(src->GetNumberOfComponents());
  const char* from = static_cast<const char*>(src->GetVoidPointer(0));
  char* to = static_cast<char*>(out->GetVoidPointer(0));
  for (size_t i = 0; i < ids.size(); i++)
    std::memcpy(to + i * tuple, from + static_cast<size_t>(ids[i]) * tuple, tuple);
  return out;
}

// What a request asks of the reader: the time (when it names one) and the piece, with
// the ghost levels. False, with the reason, when the piece request is not valid.
struct PieceRequest
{
  bool HasTime = false;
  double Time = 0;
  int Pieces = 1, Piece = 0, Ghosts = 0;
};

static bool ReadRequest(vtkInformation* outInfo, PieceRequest& r, std::string& why)
{
  using SDDP = vtkStreamingDemandDrivenPipeline;
  r = PieceRequest();
  if (outInfo->Has(SDDP::UPDATE_TIME_STEP()))
  {
    r.HasTime = true;
    r.Time = outInfo->Get(SDDP::UPDATE_TIME_STEP());
  }
  if (outInfo->Has(SDDP::UPDATE_NUMBER_OF_PIECES()))
    r.Pieces = outInfo->Get(SDDP::UPDATE_NUMBER_OF_PIECES());
  if (outInfo->Has(SDDP::UPDATE_PIECE_NUMBER()))
    r.Piece = outInfo->Get(SDDP::UPDATE_PIECE_NUMBER());
  if (outInfo->Has(SDDP::UPDATE_NUMBER_OF_GHOST_LEVELS()))
    r.Ghosts = outInfo->Get(SDDP::UPDATE_NUMBER_OF_GHOST_LEVELS());
  if (r.Pieces < 1 || r.Piece < 0 || r.Piece >= r.Pieces || r.Ghosts < 0)
  {
    std::ostringstream m;
    m << "Invalid piece request: piece " << r.Piece << " of " << r.Pieces << ", " << r.Ghosts
      << " ghost levels.";
    why = m.str();
    return false;
  }
  return true;
}

//------------------------------------------------------------------------------
int vtkSTMReader::RequestData(
  vtkInformation*, vtkInformationVector**, vtkInformationVector* outputVector)
{
  Internals& in = *this->Internal;
  vtkInformation* outInfo = outputVector->GetInformationObject(0);
  vtkUnstructuredGrid* output = vtkUnstructuredGrid::GetData(outInfo);
  if (in.Parts)
    return this->RequestPartitioned(outInfo, output);
  if (!in.Decoder || in.Times.empty())
  {
    vtkErrorMacro("No .stm file is open.");
    return 0;
  }

  // A piece request (a parallel run, or a streaming filter): a disjoint share of the
  // cells, with the points they use, their global ids and the ghost levels asked for.
  PieceRequest req;
  std::string bad;
  if (!ReadRequest(outInfo, req, bad))
  {
    vtkErrorMacro(<< bad);
    return 0;
  }
  const vtkIdType frame = req.HasTime ? in.NearestFrame(req.Time) : 0;
  const int pieces = req.Pieces, piece = req.Piece, ghosts = req.Ghosts;
  const bool split = pieces > 1;
  if (split)
  {
    std::string why;
    if (!in.MakeShare(pieces, piece, ghosts, why))
    {
      vtkErrorMacro("Cannot read piece " << piece << " of " << pieces << " of " << this->FileName
                                         << ": " << why);
      return 0;
    }
  }
  // The decoder decodes only the vertex groups of the share's points (its own and its
  // ghosts'): the time and memory of a time step fall as ranks are added (issue 16).
  // Told once per share; a serial read after a piece read gets every vertex again.
  // An empty share (more pieces than cells) decodes nothing at all: a subset of 0 ids
  // would mean every vertex to stm_decoder_set_vertex_subset.
  const bool nothing = split && in.Piece.Points.empty();
  const int subset = split ? in.ShareGeneration : -1;
  if (!nothing && subset != in.SubsetGeneration)
  {
    std::vector<uint32_t> ids(in.Piece.Points.begin(), in.Piece.Points.end());
    stm_status sst = stm_decoder_set_vertex_subset(
      in.Decoder, split ? ids.size() : 0, split ? ids.data() : nullptr);
    if (sst != STM_OK)
    {
      vtkErrorMacro("Cannot restrict the decoder to piece " << piece << ": "
                                                         << stm_status_string(sst) << " ("
                                                         << stm_decoder_error_detail(in.Decoder)
                                                         << ")");
      return 0;
    }
    in.SubsetGeneration = subset;
  }

  // One frame, decoded straight into the points' storage: double when the file
  // records float64 input (each segment's origin added in double), float otherwise.
  // A new array each time: outputs handed downstream earlier must not change under
  // their consumers.
  vtkSmartPointer<vtkDataArray> xyz;
  stm_status st;
  if (nothing)
  {
    if (in.Precision == 64)
      xyz = vtkSmartPointer<vtkDoubleArray>::New();
    else
      xyz = vtkSmartPointer<vtkFloatArray>::New();
    xyz->SetNumberOfComponents(3);
    st = STM_OK;
  }
  else if (in.Precision == 64)
  {
    vtkSmartPointer<vtkDoubleArray> d = vtkSmartPointer<vtkDoubleArray>::New();
    d->SetNumberOfComponents(3);
    d->SetNumberOfTuples(static_cast<vtkIdType>(in.NumVertices));
    st = stm_decoder_read_frames_f64(in.Decoder, static_cast<uint64_t>(frame), 1, d->GetPointer(0));
    xyz = d;
  }
  else
  {
    vtkSmartPointer<vtkFloatArray> f = vtkSmartPointer<vtkFloatArray>::New();
    f->SetNumberOfComponents(3);
    f->SetNumberOfTuples(static_cast<vtkIdType>(in.NumVertices));
    st = stm_decoder_read_frame(in.Decoder, static_cast<uint64_t>(frame), f->GetPointer(0));
    xyz = f;
  }
  if (st != STM_OK)
  {
    vtkErrorMacro("Cannot decode frame " << frame << " of " << this->FileName << ": "
                                         << stm_status_string(st) << " ("
                                         << stm_decoder_error_detail(in.Decoder) << ")");
    return 0;
  }
  if (split && !nothing)
  {
    // The share's points, gathered from the decoded frame.
    const Internals::Share& sh = in.Piece;
    vtkSmartPointer<vtkDataArray> mine;
    mine.TakeReference(xyz->NewInstance());
    mine->SetNumberOfComponents(3);
    mine->SetNumberOfTuples(static_cast<vtkIdType>(sh.Points.size()));
    if (in.Precision == 64)
      GatherPoints(sh.Points, vtkDoubleArray::SafeDownCast(xyz)->GetPointer(0),
        vtkDoubleArray::SafeDownCast(mine)->GetPointer(0));
    else
      GatherPoints(sh.Points, vtkFloatArray::SafeDownCast(xyz)->GetPointer(0),
        vtkFloatArray::SafeDownCast(mine)->GetPointer(0));
    xyz = mine;
  }
  vtkNew<vtkPoints> points;
  points->SetData(xyz);

  // The segment of the frame, from the file's index; read_frame has just read and
  // parsed its chunk, so its labels and facts cost a copy only.
  uint32_t segment = 0;
  st = stm_decoder_segment_of_frame(in.Decoder, static_cast<uint64_t>(frame), &segment,
    nullptr, nullptr);
  if (st == STM_OK && in.LabelsSegment != static_cast<int64_t>(segment))
  {
    vtkSmartPointer<vtkUnsignedIntArray> labels = vtkSmartPointer<vtkUnsignedIntArray>::New();
    labels->SetName("stm_group");
    labels->SetNumberOfTuples(static_cast<vtkIdType>(in.NumVertices));
    st = stm_decoder_segment_labels(in.Decoder, segment, labels->GetPointer(0));
    if (st != STM_OK)
    {
      vtkErrorMacro("Cannot read the groups of segment " << segment << " of " << this->FileName
                                                         << ": " << stm_status_string(st) << " ("
                                                         << stm_decoder_error_detail(in.Decoder)
                                                         << ")");
      return 0;
    }
    st = stm_decoder_segment_info(in.Decoder, segment, nullptr, nullptr, nullptr,
      &in.SegmentCase, nullptr, &in.SegmentGroups);
    if (st != STM_OK)
    {
      vtkErrorMacro("Cannot read segment " << segment << " of " << this->FileName << ": "
                                           << stm_status_string(st) << " ("
                                           << stm_decoder_error_detail(in.Decoder) << ")");
      return 0;
    }
    st = stm_decoder_segment_stats(in.Decoder, segment, &in.SegmentStats);
    if (st != STM_OK)
    {
      vtkErrorMacro("Cannot read the record of segment " << segment << " of " << this->FileName
                                                         << ": " << stm_status_string(st) << " ("
                                                         << stm_decoder_error_detail(in.Decoder)
                                                         << ")");
      return 0;
    }
    in.Labels = labels;
    in.LabelsSegment = segment;
  }
  if (!in.HaveFileStats)
  {
    // Once per file: every segment's record combined (reads each chunk, decodes none).
    // A damaged segment elsewhere must not hide this frame (it is reported when a
    // time step inside it is asked for): the file's figures are then left out.
    st = stm_decoder_stats(in.Decoder, &in.FileStats);
    if (st != STM_OK)
    {
      vtkWarningMacro("Cannot read the records of every segment of "
        << this->FileName << " (" << stm_status_string(st) << ": "
        << stm_decoder_error_detail(in.Decoder) << "); the file's STM_* figures are left out.");
      std::memset(&in.FileStats, 0, sizeof in.FileStats);
    }
    in.HaveFileStats = true;
  }

  output->SetPoints(points);
  if (split)
  {
    const Internals::Share& sh = in.Piece;
    output->SetCells(sh.CellTypes, sh.Cells);
    vtkNew<vtkUnsignedIntArray> labels;
    labels->SetName("stm_group");
    labels->SetNumberOfTuples(static_cast<vtkIdType>(sh.Points.size()));
    for (size_t i = 0; i < sh.Points.size(); i++)
      labels->SetValue(static_cast<vtkIdType>(i), in.Labels->GetValue(sh.Points[i]));
    output->GetPointData()->AddArray(labels);
    output->GetPointData()->SetGlobalIds(sh.PointIds);
    output->GetPointData()->AddArray(sh.PointGhosts);
    output->GetCellData()->SetGlobalIds(sh.CellIds);
    if (ghosts > 0)
      output->GetCellData()->AddArray(sh.CellGhosts);
  }
  else
  {
    output->SetCells(in.CellTypes, in.Cells);
    output->GetPointData()->AddArray(in.Labels);
  }
  output->GetPointData()->SetActiveScalars("stm_group");
  vtkFieldData* fd = output->GetFieldData();

  // The enabled arrays: a static one decoded once per file (and gathered once per
  // share), a time-varying one at this frame; a piece keeps the tuples of its points
  // and of its cells (ghosts included), in the piece's order.
  std::vector<vtkIdType> shareCells;
  if (split)
  {
    vtkIdTypeArray* ids = in.Piece.CellIds;
    shareCells.assign(ids->GetPointer(0), ids->GetPointer(0) + ids->GetNumberOfTuples());
  }
  const vtkIdType outCells = output->GetNumberOfCells();
  for (Internals::Array& a : in.Arrays)
  {
    const bool cell = a.Association == STM_CELL_DATA;
    vtkDataArraySelection* sel =
      cell ? this->CellDataArraySelection : this->PointDataArraySelection;
    if (!sel->ArrayIsEnabled(a.Name.c_str()))
      continue;
    const char* what = cell ? "cell" : "point";
    const uint64_t expect = cell ? static_cast<uint64_t>(in.Cells->GetNumberOfCells())
                                 : static_cast<uint64_t>(in.NumVertices);
    if (a.Tuples != expect)
    {
      vtkErrorMacro("Cannot read " << what << " array " << a.Name << " of " << this->FileName
                                   << ": it has " << a.Tuples << " tuples where the mesh has "
                                   << expect);
      return 0;
    }
    vtkSmartPointer<vtkDataArray> full = a.Static ? a.Full : nullptr;
    if (!full)
    {
      full.TakeReference(NewArrayOf(a.DType));
      if (!full)
      {
        vtkErrorMacro("Cannot read " << what << " array " << a.Name << " of " << this->FileName
                                     << ": unknown dtype " << static_cast<int>(a.DType));
        return 0;
      }
      full->SetName(a.Name.c_str());
      full->SetNumberOfComponents(static_cast<int>(a.Components));
      full->SetNumberOfTuples(nothing ? 0 : static_cast<vtkIdType>(a.Tuples));
      st = nothing ? STM_OK
                   : stm_decoder_read_array(in.Decoder, a.Index,
                       a.Static ? 0 : static_cast<uint64_t>(frame), 1, full->GetVoidPointer(0));
      if (st != STM_OK)
      {
        vtkErrorMacro("Cannot decode " << what << " array " << a.Name << " at frame " << frame
                                       << " of " << this->FileName << ": "
                                       << stm_status_string(st) << " ("
                                       << stm_decoder_error_detail(in.Decoder) << ")");
        return 0;
      }
      if (a.Static && !nothing)
        a.Full = full;
    }
    vtkSmartPointer<vtkDataArray> mine = full;
    if (split)
    {
      if (a.Static && a.Piece && a.PieceGeneration == in.ShareGeneration)
        mine = a.Piece;
      else
      {
        mine = GatherTuples(full, cell ? shareCells : in.Piece.Points);
        if (a.Static)
        {
          a.Piece = mine;
          a.PieceGeneration = in.ShareGeneration;
        }
      }
    }
    if (cell && mine->GetNumberOfTuples() != outCells)
    {
      vtkErrorMacro("Cannot read cell array " << a.Name << " of " << this->FileName
                                              << ": the file has no cells to carry it");
      return 0;
    }
    (cell ? static_cast<vtkDataSetAttributes*>(output->GetCellData())
          : static_cast<vtkDataSetAttributes*>(output->GetPointData()))
      ->AddArray(mine);
    if (a.StatsState == 0)
    {
      // Once per file and array: its chunks' records (read, not decoded).
      a.StatsState = stm_decoder_array_stats(in.Decoder, a.Index, &a.Stats) == STM_OK ? 1 : -1;
      if (a.StatsState < 0)
        vtkWarningMacro("Cannot read the record of " << what << " array " << a.Name << " of "
                                                     << this->FileName << " ("
                                                     << stm_decoder_error_detail(in.Decoder)
                                                     << "); its STM_* figures are left out.");
    }
    if (a.StatsState > 0)
    {
      const std::string p = std::string("STM_") + what + "_" + a.Name + "_";
      AddDoubleField(fd, (p + "bound").c_str(), a.Stats.bound);
      AddDoubleField(fd, (p + "max_error").c_str(), a.Stats.max_error);
      vtkNew<vtkTypeInt64Array> bytes;
      bytes->SetName((p + "bytes").c_str());
      bytes->SetNumberOfTuples(1);
      bytes->SetValue(0, static_cast<vtkTypeInt64>(a.Stats.bytes));
      fd->AddArray(bytes);
    }
  }
  AddIntField(fd, "stm_segment", static_cast<int>(segment));
  AddIntField(fd, "stm_segment_case", static_cast<int>(in.SegmentCase));
  AddIntField(fd, "stm_num_groups", static_cast<int>(in.SegmentGroups));
  AddIntField(fd, "stm_frame", static_cast<int>(frame));
  AddIntField(fd, "STM_input_precision", static_cast<int>(in.Precision));
  AddIntField(fd, "STM_stats_recorded", in.FileStats.recorded ? 1 : 0);
  if (in.FileStats.recorded)
    AddStatsFields(fd, "STM_", in.FileStats);
  if (in.SegmentStats.recorded)
    AddStatsFields(fd, "STM_segment_", in.SegmentStats);

  output->GetInformation()->Set(vtkDataObject::DATA_TIME_STEP(), in.Times[frame]);
  this->CurrentFrame = frame;
  return 1;
}

//------------------------------------------------------------------------------
int vtkSTMReader::RequestPartitioned(vtkInformation* outInfo, vtkUnstructuredGrid* output)
{
  Internals& in = *this->Internal;
  PieceRequest req;
  std::string why;
  if (!ReadRequest(outInfo, req, why))
  {
    vtkErrorMacro(<< why);
    return 0;
  }
  const vtkIdType frame = req.HasTime ? in.NearestFrame(req.Time) : 0;
  const int pieces = req.Pieces, piece = req.Piece, ghosts = req.Ghosts;
  why.clear();
  std::vector<std::string> warnings;
  vtkNew<vtkUnstructuredGrid> piecegrid;
  const bool ok = in.Parts->Read(in.Times[frame], pieces, piece, ghosts,
    this->PointDataArraySelection, this->CellDataArraySelection, this->DecoderThreads, piecegrid,
    why, warnings);
  for (const std::string& w : warnings)
    vtkWarningMacro(<< this->FileName << ": " << w);
  if (!ok)
  {
    // Nothing of a failed request reaches the output.
    vtkErrorMacro("Cannot read the partitioned dataset " << this->FileName << ": " << why);
    output->Initialize();
    return 0;
  }
  output->ShallowCopy(piecegrid);
  output->GetInformation()->Set(vtkDataObject::DATA_TIME_STEP(), in.Times[frame]);
  this->CurrentFrame = frame;
  return 1;
}

//------------------------------------------------------------------------------
void vtkSTMReader::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "FileName: " << (this->FileName ? this->FileName : "(none)") << "\n";
  os << indent << "Frames: " << this->GetNumberOfFrames() << "\n";
  os << indent << "Vertices: " << this->GetNumberOfVertices() << "\n";
  os << indent << "Segments: " << this->GetNumberOfSegments() << "\n";
  os << indent << "Truncated: " << this->GetIsTruncated() << "\n";
  os << indent << "InputPrecision: " << this->GetInputPrecision() << "\n";
  os << indent << "DecoderThreads: " << this->DecoderThreads << "\n";
  os << indent << "CurrentFrame: " << this->CurrentFrame << "\n";
}
