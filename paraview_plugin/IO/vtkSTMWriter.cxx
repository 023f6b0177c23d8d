// vtkSTMWriter: a temporal vtkPointSet with fixed cells to a libstm (.stm) file.
// All time steps are written in one Write(), which updates the pipeline once per step
// (REQUEST_UPDATE_EXTENT asks for step k's time).  The loop lives in Write() rather
// than in the executive's CONTINUE_EXECUTING loop: when an upstream algorithm fails
// in the middle of that loop, vtkStreamingDemandDrivenPipeline::Update spins forever
// (ContinueExecuting stays set while nothing executes any more).
#include "vtkSTMWriter.h"

#include "vtkCellData.h"
#include "vtkCellType.h"
#include "vtkCellTypes.h"
#include "vtkCommunicator.h"
#include "vtkCompositeDataSet.h"
#include "vtkDataArray.h"
#include "vtkDataSetAttributes.h"
#include "vtkDataObject.h"
#include "vtkErrorCode.h"
#include "vtkIdList.h"
#include "vtkIdTypeArray.h"
#include "vtkMultiProcessController.h"
#include "vtkUnsignedCharArray.h"
#include "vtkUnstructuredGrid.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkPointSet.h"
#include "vtkPoints.h"
#include "vtkStreamingDemandDrivenPipeline.h"

#include <stm.h>

#include <vtksys/SystemTools.hxx>

#ifdef __linux__
#include <dlfcn.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

// vtkErrorMacro, with the message kept for LastWriteError.
#define STMWriterError(x)                                                                     \
  do                                                                                       \
  {                                                                                        \
    std::ostringstream stmWriterMessage_;                                                  \
    stmWriterMessage_ << x;                                                                \
    this->ReportError(stmWriterMessage_.str());                                            \
  } while (0)

vtkStandardNewMacro(vtkSTMWriter);

namespace
{
// One OpenBLAS thread while a write runs, the count restored after (as the stm tool runs
// OpenBLAS, tools/cli_blas.c).  The trajectory codec's PCA calls BLAS and LAPACK, and
// OpenBLAS splits their sums by its thread count, so the last bits of a basis step,
// and so the file, depended on the cores OpenBLAS saw: the same input written by one
// pvbatch and by 2 MPI ranks (rank 0 bound to one core) differed in 30 bytes, the
// decoded frames by 2.4e-6 (test_mpi_pieces.py).  libstm's own threads are opt-in; this
// makes OpenBLAS's so for the writer.  Both sonames: Debian's liblapack.so.3 calls
// libopenblas.so.0, libstm's BLAS calls go to libblas.so.3, and each keeps its own count.
class OneBlasThread
{
public:
  OneBlasThread()
  {
#ifdef __linux__
    static const char* const names[] = { "libopenblas.so.0", "libblas.so.3" };
    for (const char* name : names)
    {
      void* lib = dlopen(name, RTLD_LAZY | RTLD_NOLOAD); // only one already loaded
      if (!lib)
        continue;
      void* setSym = dlsym(lib, "openblas_set_num_threads");
      void* getSym = dlsym(lib, "openblas_get_num_threads");
      if (setSym && getSym && this->Count < 2)
      {
        Saved& s = this->Kept[this->Count++];
        std::memcpy(&s.Set, &setSym, sizeof(s.Set)); // object to function pointer
        int (*get)(void) = nullptr;
        std::memcpy(&get, &getSym, sizeof(get));
        s.Threads = get();
        s.Set(1);
      }
      dlclose(lib); // the library stays loaded: it was before
    }
#endif
  }
  ~OneBlasThread()
  {
    while (this->Count > 0)
    {
      const Saved& s = this->Kept[--this->Count];
      s.Set(s.Threads);
    }
  }
  OneBlasThread(const OneBlasThread&) = delete;
  OneBlasThread& operator=(const OneBlasThread&) = delete;

private:
  struct Saved
  {
    void (*Set)(int);
    int Threads;
  };
  Saved Kept[2];
  int Count = 0;
};

// The VTK cell types libstm accepts (stm.h, stm_cell_type).
bool IsSupportedCellType(int type)
{
  switch (type)
  {
    case STM_CELL_VERTEX:
    case STM_CELL_LINE:
    case STM_CELL_POLY_LINE:
    case STM_CELL_TRIANGLE:
    case STM_CELL_POLYGON:
    case STM_CELL_QUAD:
    case STM_CELL_TETRA:
    case STM_CELL_HEXAHEDRON:
    case STM_CELL_WEDGE:
    case STM_CELL_PYRAMID:
    case STM_CELL_QUADRATIC_EDGE:
    case STM_CELL_QUADRATIC_TRIANGLE:
    case STM_CELL_QUADRATIC_QUAD:
    case STM_CELL_QUADRATIC_TETRA:
    case STM_CELL_QUADRATIC_HEXAHEDRON:
    case STM_CELL_QUADRATIC_WEDGE:
    case STM_CELL_QUADRATIC_PYRAMID:
    case STM_CELL_BIQUADRATIC_QUAD:
    case STM_CELL_TRIQUADRATIC_HEXAHEDRON:
    case STM_CELL_BIQUADRATIC_TRIANGLE:
      return true;
    default:
      return false;
  }
}

struct CellLayout
{
  std::vector<uint8_t> Types;
  std::vector<uint32_t> Offsets{ 0 };
  std::vector<uint32_t> Connectivity;

  bool operator==(const CellLayout& o) const
  {
    return this->Types == o.Types && this->Offsets == o.Offsets &&
      this->Connectivity == o.Connectivity;
  }
};

// What to do with a cell type libstm does not store, for the error message.
const char* AdviceFor(int type)
{
  if (type == VTK_TRIANGLE_STRIP)
    return "apply Triangulate first";
  if (type == VTK_POLYHEDRON || type == VTK_CONVEX_POINT_SET)
    return "apply Tetrahedralize first";
  if (type == VTK_EMPTY_CELL)
    return "remove the empty cells first (Clean to Grid)";
  // Variable-order Lagrange and Bezier cells (and the abstract higher-order ones).
  if (type >= VTK_HIGHER_ORDER_EDGE && type <= VTK_BEZIER_PYRAMID)
    return "apply Tessellate first: libstm stores linear cells and VTK's fixed-size "
           "quadratic cells (VTK types 21-29 and 34), not Lagrange or Bezier cells of "
           "any order";
  // The other quadratic variants (quadratic-linear, cubic line, quadratic polygon,
  // triquadratic pyramid) and anything else.
  return "apply Tessellate first: libstm stores linear cells and the quadratic cells of "
         "VTK types 21-29 and 34";
}

// The cells of any vtkPointSet in libstm's layout; false (with a reason) for a cell
// libstm cannot store.  VTK_VOXEL and VTK_PIXEL (a hexahedron and a quad whose points
// VTK numbers row by row) are stored as VTK_HEXAHEDRON and VTK_QUAD with their points
// in those types' order: the same cells, which the reader gives back under those
// types.
bool GatherCells(vtkPointSet* ds, CellLayout& out, std::string& why)
{
  static const int voxelToHex[8] = { 0, 1, 3, 2, 4, 5, 7, 6 };
  static const int pixelToQuad[4] = { 0, 1, 3, 2 };
  out = CellLayout();
  const vtkIdType numCells = ds->GetNumberOfCells();
  out.Types.reserve(static_cast<size_t>(numCells));
  out.Offsets.reserve(static_cast<size_t>(numCells) + 1);
  vtkNew<vtkIdList> ids;
  for (vtkIdType c = 0; c < numCells; c++)
  {
    const int type = ds->GetCellType(c);
    const bool voxel = type == VTK_VOXEL, pixel = type == VTK_PIXEL;
    if (!IsSupportedCellType(type) && !voxel && !pixel)
    {
      const char* name = vtkCellTypes::GetClassNameFromTypeId(type);
      why = "cell " + std::to_string(c) + " is a " + (name ? name : "cell") + " (VTK type " +
        std::to_string(type) + "), which libstm does not store: " + AdviceFor(type);
      return false;
    }
    ds->GetCellPoints(c, ids);
    out.Types.push_back(static_cast<uint8_t>(voxel ? VTK_HEXAHEDRON : pixel ? VTK_QUAD : type));
    for (vtkIdType i = 0; i < ids->GetNumberOfIds(); i++)
    {
      const vtkIdType j = voxel ? voxelToHex[i] : pixel ? pixelToQuad[i] : i;
      out.Connectivity.push_back(static_cast<uint32_t>(ids->GetId(j)));
    }
    out.Offsets.push_back(static_cast<uint32_t>(out.Connectivity.size()));
  }
  return true;
}
}

struct vtkSTMWriter::Internals
{
  std::string LastWriteError; // the errors of the last Write(), one per line
  stm_encoder* Encoder = nullptr;
  std::vector<double> Times; // the input's TIME_STEPS; empty = one frame
  size_t Step = 0;           // the time step being written
  bool InWrite = false;      // inside Write()'s loop over the time steps
  vtkIdType NumPoints = 0;
  CellLayout Cells;
  std::vector<float> Frame;     // float points not in VTK's standard layout
  std::vector<double> Frame64; // double points not in the standard layout, other types

  // The point and cell arrays stored (declared at step 0, pushed at every step).
  struct Array
  {
    std::string Name;
    bool Cell = false;
    int VtkType = 0;
    stm_dtype DType = STM_DTYPE_FLOAT64;
    int Components = 1;
    uint32_t Index = 0;
    bool Static = false; // declared STM_ARRAY_STATIC: pushed at step 0 only
  };
  std::vector<Array> Arrays;
  // The arrays of the step being written, in the order of Arrays from step 1 on.
  std::vector<std::pair<Array, vtkDataArray*>> Found;
  // What the last finished file stored (GetStoredArray*).
  struct Stored
  {
    int Association;
    std::string Name;
    stm_array_stats Stats;
    std::string What; // "(float64, 3 components, static)"

    std::string Line() const
    {
      std::ostringstream line;
      line << (this->Association ? "cell" : "point") << " array " << this->Name << " "
           << this->What << ": " << (this->Stats.bound > 0 ? "bound " : "exact");
      if (this->Stats.bound > 0)
        line << this->Stats.bound << ", max error " << this->Stats.max_error;
      line << ", " << this->Stats.bytes << " bytes for " << this->Stats.num_values << " values\n";
      return line.str();
    }
  };
  std::vector<Stored> Report;
  std::string ReportText;
  // ArrayRangeOfAllSteps: a first pass over the time steps that only measures the
  // float arrays' ranges (finite values, every component), keyed (cell?, name).
  bool PrePass = false;
  std::map<std::pair<bool, std::string>, std::pair<double, double>> Ranges;
  // DetectStaticArrays: step 0's values of every array, and the arrays found to
  // change in the first pass; the others are static.
  std::map<std::pair<bool, std::string>, vtkSmartPointer<vtkDataArray>> First;
  std::set<std::pair<bool, std::string>> Varies;

  // The file the encoder writes: FileName, or this rank's part of a .pstm.
  std::string Path;
  // A partitioned write (FileName ends in .pstm): one part per rank with a piece.
  bool Parts = false;
  bool NoPart = false;   // this rank's piece is empty at step 0: it writes no part
  bool Complete = false; // FinishWrite left a complete file at Path
  double Box[6] = { 1e308, -1e308, 1e308, -1e308, 1e308, -1e308 }; // first pass
  double SharedExtent = 0; // the reference extent every rank agreed on
  // The pieces' point and cell GlobalIds, stored as stm_global_point_ids and
  // stm_global_cell_ids ([0] points, [1] cells) when every piece has them; step 0's
  // values are checked at every later step.
  bool StoreIds[2] = { false, false };
  uint32_t IdsIndex[2] = { 0, 0 };
  std::vector<int64_t> Ids[2];

  void Reset()
  {
    stm_encoder_free(this->Encoder); // removes the temporary file when unfinished
    this->Encoder = nullptr;
    this->Step = 0;
    this->NumPoints = 0;
    this->Cells = CellLayout();
    this->Arrays.clear();
    this->Found.clear();
    this->Ids[0].clear();
    this->Ids[1].clear();
  }
};

namespace
{
// The controller of a parallel run, or nullptr for one process.
vtkMultiProcessController* Parallel()
{
  vtkMultiProcessController* c = vtkMultiProcessController::GetGlobalController();
  return c && c->GetNumberOfProcesses() > 1 ? c : nullptr;
}

// v[i] = op over every rank of v[i] (nothing to do for one process).
void ReduceAll(std::vector<double>& v, int op)
{
  if (vtkMultiProcessController* c = Parallel())
  {
    std::vector<double> out(v.size());
    c->AllReduce(v.data(), out.data(), static_cast<vtkIdType>(v.size()), op);
    v.swap(out);
  }
}

int RankOf()
{
  vtkMultiProcessController* c = Parallel();
  return c ? c->GetLocalProcessId() : 0;
}

bool IsIndexName(const char* name)
{
  const std::string n = name ? name : "";
  return n.size() > 5 && vtksys::SystemTools::LowerCase(n.substr(n.size() - 5)) == ".pstm";
}

// The part of rank `rank` of the index `index`: its path relative to the index's
// directory (STEM/STEM_RANK.stm, docs/format.md) and the path to open.
std::string PartEntry(const std::string& index, int rank)
{
  const std::string stem = vtksys::SystemTools::GetFilenameWithoutLastExtension(
    vtksys::SystemTools::GetFilenameName(index));
  return stem + "/" + stem + "_" + std::to_string(rank) + ".stm";
}

std::string PartPath(const std::string& index, int rank)
{
  const std::string dir = vtksys::SystemTools::GetFilenamePath(index);
  return (dir.empty() ? std::string() : dir + "/") + PartEntry(index, rank);
}

// The point (or cell) GlobalIds of a piece when they are one integer per point (cell).
vtkDataArray* GlobalIdsOf(vtkPointSet* ds, bool cells)
{
  vtkDataArray* a = cells ? ds->GetCellData()->GetGlobalIds() : ds->GetPointData()->GetGlobalIds();
  const vtkIdType n = cells ? ds->GetNumberOfCells() : ds->GetNumberOfPoints();
  return a && a->GetNumberOfComponents() == 1 && a->GetNumberOfTuples() == n ? a : nullptr;
}

// FNV-1a of a string, exact in a double.
double Signature(const std::string& text)
{
  uint32_t h = 2166136261u;
  for (unsigned char c : text)
    h = (h ^ c) * 16777619u;
  return static_cast<double>(h);
}
}

//------------------------------------------------------------------------------
vtkSTMWriter::vtkSTMWriter()
  : Internal(new Internals)
{
  // libstm's own defaults, so the writer and the stm tool agree.
  double v = 0;
  stm_param_bounds(STM_PARAM_CODEC, nullptr, nullptr, &v);
  this->Codec = static_cast<int>(v);
  stm_param_bounds(STM_PARAM_MODE, nullptr, nullptr, &v);
  this->Mode = static_cast<int>(v);
  stm_param_bounds(STM_PARAM_TARGET_KG, nullptr, nullptr, &v);
  this->TargetKG = v;
  stm_param_bounds(STM_PARAM_TARGET_MOTION, nullptr, nullptr, &v);
  this->TargetMotion = v;
  stm_param_bounds(STM_PARAM_TARGET_STED, nullptr, nullptr, &v);
  this->TargetSTED = v;
  stm_param_bounds(STM_PARAM_TARGET_NORMAL, nullptr, nullptr, &v);
  this->TargetNormal = v;
  stm_param_bounds(STM_PARAM_TARGET_NORMAL_P95, nullptr, nullptr, &v);
  this->TargetNormalP95 = v;
  stm_param_bounds(STM_PARAM_REORDER, nullptr, nullptr, &v);
  this->Reorder = static_cast<int>(v);
  stm_param_bounds(STM_PARAM_MAX_ERROR, nullptr, nullptr, &v);
  this->MaxError = v;
  stm_param_bounds(STM_PARAM_MAX_ERROR_REL, nullptr, nullptr, &v);
  this->MaxErrorRel = v;
  stm_param_bounds(STM_PARAM_REFERENCE_EXTENT, nullptr, nullptr, &v);
  this->ReferenceExtent = v;
  stm_param_bounds(STM_PARAM_OMEGA, nullptr, nullptr, &v);
  this->Omega = v;
  stm_param_bounds(STM_PARAM_QUANT_BITS, nullptr, nullptr, &v);
  this->QuantBits = static_cast<int>(v);
  stm_param_bounds(STM_PARAM_BLOCK_FRAMES, nullptr, nullptr, &v);
  this->BlockFrames = static_cast<int>(v);
  stm_param_bounds(STM_PARAM_GROUPS, nullptr, nullptr, &v);
  this->Groups = static_cast<int>(v);
  stm_param_bounds(STM_PARAM_GAMMA_MAX, nullptr, nullptr, &v);
  this->GammaMax = static_cast<int>(v);
  this->LastKGPercent = this->LastMaxError = this->LastMotionPercent =
    std::numeric_limits<double>::quiet_NaN();
}

vtkSTMWriter::~vtkSTMWriter()
{
  this->Internal->Reset();
  delete this->Internal;
  this->SetFileName(nullptr);
  this->SetDropArrayNames(nullptr);
  this->SetArrayBounds(nullptr);
  this->SetArrayRmsTargets(nullptr);
}

int vtkSTMWriter::FillInputPortInformation(int, vtkInformation* info)
{
  info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkPointSet");
  return 1;
}

//------------------------------------------------------------------------------
vtkTypeBool vtkSTMWriter::ProcessRequest(
  vtkInformation* request, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  if (request->Has(vtkDemandDrivenPipeline::REQUEST_INFORMATION()))
    return this->RequestInformation(request, inputVector, outputVector);
  if (request->Has(vtkStreamingDemandDrivenPipeline::REQUEST_UPDATE_EXTENT()))
    return this->RequestUpdateExtent(request, inputVector, outputVector);
  return this->Superclass::ProcessRequest(request, inputVector, outputVector);
}

int vtkSTMWriter::RequestInformation(vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector*)
{
  Internals& in = *this->Internal;
  vtkInformation* inInfo = inputVector[0]->GetInformationObject(0);
  in.Times.clear();
  if (this->WriteAllTimeSteps && inInfo->Has(vtkStreamingDemandDrivenPipeline::TIME_STEPS()))
  {
    const int n = inInfo->Length(vtkStreamingDemandDrivenPipeline::TIME_STEPS());
    const double* t = inInfo->Get(vtkStreamingDemandDrivenPipeline::TIME_STEPS());
    in.Times.assign(t, t + n);
  }
  return 1;
}

int vtkSTMWriter::RequestUpdateExtent(vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector*)
{
  Internals& in = *this->Internal;
  vtkInformation* inInfo = inputVector[0]->GetInformationObject(0);
  if (!in.Times.empty() && in.Step < in.Times.size())
    inInfo->Set(vtkStreamingDemandDrivenPipeline::UPDATE_TIME_STEP(), in.Times[in.Step]);
  // Under MPI each rank asks for its own piece (RequestData gathers them).
  vtkMultiProcessController* ctrl = vtkMultiProcessController::GetGlobalController();
  if (ctrl && ctrl->GetNumberOfProcesses() > 1)
  {
    inInfo->Set(vtkStreamingDemandDrivenPipeline::UPDATE_PIECE_NUMBER(), ctrl->GetLocalProcessId());
    inInfo->Set(vtkStreamingDemandDrivenPipeline::UPDATE_NUMBER_OF_PIECES(),
      ctrl->GetNumberOfProcesses());
    inInfo->Set(vtkStreamingDemandDrivenPipeline::UPDATE_NUMBER_OF_GHOST_LEVELS(), 0);
  }
  return 1;
}

// The libstm dtype that holds VTK type `type` exactly; false for types a .stm file
// cannot hold (bit, string, variant arrays and the like).
static bool DTypeOf(int type, stm_dtype* out)
{
  const bool long8 = sizeof(long) == 8, id8 = sizeof(vtkIdType) == 8;
  switch (type)
  {
    case VTK_CHAR: *out = std::numeric_limits<char>::is_signed ? STM_DTYPE_INT8 : STM_DTYPE_UINT8; return true;
    case VTK_SIGNED_CHAR: *out = STM_DTYPE_INT8; return true;
    case VTK_UNSIGNED_CHAR: *out = STM_DTYPE_UINT8; return true;
    case VTK_SHORT: *out = STM_DTYPE_INT16; return true;
    case VTK_UNSIGNED_SHORT: *out = STM_DTYPE_UINT16; return true;
    case VTK_INT: *out = STM_DTYPE_INT32; return true;
    case VTK_UNSIGNED_INT: *out = STM_DTYPE_UINT32; return true;
    case VTK_LONG: *out = long8 ? STM_DTYPE_INT64 : STM_DTYPE_INT32; return true;
    case VTK_UNSIGNED_LONG: *out = long8 ? STM_DTYPE_UINT64 : STM_DTYPE_UINT32; return true;
    case VTK_LONG_LONG: *out = STM_DTYPE_INT64; return true;
    case VTK_UNSIGNED_LONG_LONG: *out = STM_DTYPE_UINT64; return true;
    case VTK_ID_TYPE: *out = id8 ? STM_DTYPE_INT64 : STM_DTYPE_INT32; return true;
    case VTK_FLOAT: *out = STM_DTYPE_FLOAT32; return true;
    case VTK_DOUBLE: *out = STM_DTYPE_FLOAT64; return true;
    default: return false;
  }
}

// libstm's name of a dtype ("float64"), never NULL.
static std::string stm_dtype_name_or(stm_dtype d)
{
  const char* n = stm_dtype_name(d);
  return n ? n : ("dtype " + std::to_string(static_cast<int>(d)));
}

// "point array velocity (double, 3 components)"
static std::string Describe(bool cell, vtkAbstractArray* a)
{
  const char* name = a->GetName();
  const int nc = a->GetNumberOfComponents();
  return std::string(cell ? "cell" : "point") + " array " + (name && *name ? name : "(unnamed)") +
    " (" + a->GetDataTypeAsString() + ", " + std::to_string(nc) +
    (nc == 1 ? " component)" : " components)");
}

// Structure rather than data: the reader's own group labels (it computes them again)
// and VTK's ghost markers.
static bool IsStructure(vtkAbstractArray* a)
{
  const char* name = a ? a->GetName() : nullptr;
  return name && (std::strcmp(name, "stm_group") == 0 ||
                   std::strcmp(name, vtkDataSetAttributes::GhostArrayName()) == 0);
}

// The comma-separated names of DropArrayNames, trimmed.
static std::set<std::string> SplitNames(const char* list)
{
  std::set<std::string> out;
  std::string item;
  std::istringstream in(list ? list : "");
  while (std::getline(in, item, ','))
  {
    const size_t b = item.find_first_not_of(" \t"), e = item.find_last_not_of(" \t");
    if (b != std::string::npos)
      out.insert(item.substr(b, e - b + 1));
  }
  return out;
}

// ArrayBounds (or ArrayRmsTargets, `property`) "NAME=REL,NAME=REL" as {name: rel};
// false with a reason for a malformed entry or a REL outside [0, 1].
static bool ParseBounds(const char* list, std::map<std::string, double>& out, std::string& why,
  const char* property = "ArrayBounds")
{
  out.clear();
  for (const std::string& item : SplitNames(list))
  {
    const size_t eq = item.rfind('=');
    char* end = nullptr;
    const std::string name = eq == std::string::npos ? "" : item.substr(0, eq);
    const std::string value = eq == std::string::npos ? "" : item.substr(eq + 1);
    const double rel = value.empty() ? -1 : std::strtod(value.c_str(), &end);
    const size_t nb = name.find_last_not_of(" \t");
    if (name.empty() || nb == std::string::npos || value.empty() || !end || *end != 0 ||
      !(rel >= 0 && rel <= 1))
    {
      why = std::string(property) + " entry \"" + item + "\" is not NAME=REL with REL in [0, 1] (0: " +
        (std::strcmp(property, "ArrayBounds") == 0 ? "exact" : "none") + ")";
      return false;
    }
    out[name.substr(0, nb + 1)] = rel;
  }
  return true;
}

//------------------------------------------------------------------------------
//------------------------------------------------------------------------------
// The pieces of every rank (Gather to rank 0) as one grid.  With global point ids on
// every non-empty piece (vtkSTMReader's, or D3's), points go back to those ids and
// each cell is kept once (ghost cells, vtkGhostType DUPLICATECELL, are left out;
// global cell ids, when every piece has them, give the cells' order), so that a file
// read in pieces is written as it was read.  Without them the pieces are appended in
// rank order, and points on the boundaries between pieces are duplicated
// (*duplicated is set).  Point and cell arrays come along (every piece must have the
// same ones: same name, type and components), point arrays at the merged points,
// cell arrays following their cells; the global ids the pieces are merged by do not
// (the merged points and cells are in their order).  nullptr, with `why`, when the
// pieces cannot be merged.
static vtkSmartPointer<vtkUnstructuredGrid> MergePieces(
  const std::vector<vtkSmartPointer<vtkDataObject>>& all, std::string& why, bool* duplicated)
{
  std::vector<vtkPointSet*> sets;
  std::vector<size_t> rankOf;
  bool ids = true, cellIds = true, asDouble = false;
  vtkIdType maxId = -1;
  *duplicated = false;
  for (size_t r = 0; r < all.size(); r++)
  {
    vtkPointSet* ps = vtkPointSet::SafeDownCast(all[r]);
    if (!ps)
    {
      why = "the piece of rank " + std::to_string(r) + " is not a point set";
      return nullptr;
    }
    if (ps->GetNumberOfPoints() == 0)
      continue;
    sets.push_back(ps);
    rankOf.push_back(r);
    auto* pid = vtkIdTypeArray::SafeDownCast(ps->GetPointData()->GetGlobalIds());
    if (!pid)
      ids = false;
    else
      for (vtkIdType i = 0; i < pid->GetNumberOfTuples(); i++)
        maxId = std::max(maxId, pid->GetValue(i));
    if (!vtkIdTypeArray::SafeDownCast(ps->GetCellData()->GetGlobalIds()))
      cellIds = false;
    if (ps->GetPoints()->GetDataType() != VTK_FLOAT)
      asDouble = true;
  }
  vtkNew<vtkPoints> points;
  points->SetDataType(asDouble ? VTK_DOUBLE : VTK_FLOAT);
  std::vector<vtkIdType> base(sets.size(), 0); // without ids: each piece's first point
  if (ids && !sets.empty())
  {
    points->SetNumberOfPoints(maxId + 1);
    std::vector<char> seen(static_cast<size_t>(maxId + 1), 0);
    for (vtkPointSet* ps : sets)
    {
      auto* pid = vtkIdTypeArray::SafeDownCast(ps->GetPointData()->GetGlobalIds());
      for (vtkIdType i = 0; i < ps->GetNumberOfPoints(); i++)
      {
        points->SetPoint(pid->GetValue(i), ps->GetPoint(i));
        seen[static_cast<size_t>(pid->GetValue(i))] = 1;
      }
    }
    const auto gap = std::find(seen.begin(), seen.end(), 0);
    if (gap != seen.end())
    {
      why = "the pieces' global point ids leave out id " + std::to_string(gap - seen.begin());
      return nullptr;
    }
  }
  else
  {
    for (size_t k = 0; k < sets.size(); k++)
    {
      base[k] = points->GetNumberOfPoints();
      for (vtkIdType i = 0; i < sets[k]->GetNumberOfPoints(); i++)
        points->InsertNextPoint(sets[k]->GetPoint(i));
    }
    *duplicated = sets.size() > 1;
  }
  struct Cell
  {
    vtkIdType order;
    int type;
    std::vector<vtkIdType> pts;
    size_t set;
    vtkIdType local;
  };
  std::vector<Cell> cells;
  vtkNew<vtkIdList> list;
  for (size_t k = 0; k < sets.size(); k++)
  {
    vtkPointSet* ps = sets[k];
    auto* pid = vtkIdTypeArray::SafeDownCast(ps->GetPointData()->GetGlobalIds());
    auto* cid = vtkIdTypeArray::SafeDownCast(ps->GetCellData()->GetGlobalIds());
    auto* ghost = vtkUnsignedCharArray::SafeDownCast(
      ps->GetCellData()->GetArray(vtkDataSetAttributes::GhostArrayName()));
    for (vtkIdType c = 0; c < ps->GetNumberOfCells(); c++)
    {
      if (ghost && (ghost->GetValue(c) & vtkDataSetAttributes::DUPLICATECELL))
        continue;
      Cell cell;
      cell.order = cellIds ? cid->GetValue(c) : static_cast<vtkIdType>(cells.size());
      cell.type = ps->GetCellType(c);
      cell.set = k;
      cell.local = c;
      ps->GetCellPoints(c, list);
      for (vtkIdType j = 0; j < list->GetNumberOfIds(); j++)
        cell.pts.push_back(ids ? pid->GetValue(list->GetId(j)) : base[k] + list->GetId(j));
      cells.push_back(std::move(cell));
    }
  }
  if (cellIds)
  {
    std::sort(cells.begin(), cells.end(), [](const Cell& a, const Cell& b) { return a.order < b.order; });
    for (size_t i = 1; i < cells.size(); i++)
      if (cells[i].order == cells[i - 1].order)
      {
        why = "two pieces hold global cell " + std::to_string(cells[i].order) +
          " without marking one as a ghost";
        return nullptr;
      }
  }
  auto grid = vtkSmartPointer<vtkUnstructuredGrid>::New();
  grid->SetPoints(points);
  grid->Allocate(static_cast<vtkIdType>(cells.size()));
  for (const Cell& c : cells)
    grid->InsertNextCell(c.type, static_cast<vtkIdType>(c.pts.size()), c.pts.data());

  // The arrays, as the first non-empty piece has them; every other piece must agree.
  for (int cellData = 0; cellData < 2 && !sets.empty(); cellData++)
  {
    auto attrs = [&](vtkPointSet* ps) -> vtkDataSetAttributes* {
      return cellData ? static_cast<vtkDataSetAttributes*>(ps->GetCellData())
                      : static_cast<vtkDataSetAttributes*>(ps->GetPointData());
    };
    const char* what = cellData ? "cell" : "point";
    vtkDataSetAttributes* first = attrs(sets[0]);
    const vtkIdType count = cellData ? static_cast<vtkIdType>(cells.size()) : points->GetNumberOfPoints();
    std::vector<vtkAbstractArray*> from(sets.size());
    for (size_t k = 1; k < sets.size(); k++)
      for (int i = 0; i < attrs(sets[k])->GetNumberOfArrays(); i++)
      {
        vtkAbstractArray* a = attrs(sets[k])->GetAbstractArray(i);
        if (a && a != attrs(sets[k])->GetGlobalIds() && a->GetName() &&
          std::strcmp(a->GetName(), vtkDataSetAttributes::GhostArrayName()) != 0 &&
          !first->GetAbstractArray(a->GetName()))
        {
          why = "the piece of rank " + std::to_string(rankOf[k]) + " has " +
            Describe(cellData != 0, a) + ", which rank " + std::to_string(rankOf[0]) +
            "'s piece has not";
          return nullptr;
        }
      }
    for (int i = 0; i < first->GetNumberOfArrays(); i++)
    {
      vtkAbstractArray* ref = first->GetAbstractArray(i);
      if (!ref || ref == first->GetGlobalIds() ||
        (ref->GetName() && std::strcmp(ref->GetName(), vtkDataSetAttributes::GhostArrayName()) == 0))
        continue;
      const std::string name = ref->GetName() ? ref->GetName() : "";
      for (size_t k = 0; k < sets.size(); k++)
      {
        vtkAbstractArray* a = name.empty() ? (k == 0 ? ref : nullptr)
                                           : attrs(sets[k])->GetAbstractArray(name.c_str());
        if (!a || a->GetDataType() != ref->GetDataType() ||
          a->GetNumberOfComponents() != ref->GetNumberOfComponents())
        {
          why = "the piece of rank " + std::to_string(rankOf[k]) +
            (a ? " has " + Describe(cellData != 0, a) + " where rank " +
                 std::to_string(rankOf[0]) + " has " + Describe(cellData != 0, ref)
               : " has no " + std::string(what) + " array " +
                 (name.empty() ? std::string("(unnamed)") : name) + ", which rank " +
                 std::to_string(rankOf[0]) + "'s piece has");
          return nullptr;
        }
        from[k] = a;
      }
      vtkSmartPointer<vtkAbstractArray> out;
      out.TakeReference(ref->NewInstance());
      out->SetName(ref->GetName());
      out->SetNumberOfComponents(ref->GetNumberOfComponents());
      out->SetNumberOfTuples(count);
      if (cellData)
      {
        for (size_t j = 0; j < cells.size(); j++)
          out->SetTuple(static_cast<vtkIdType>(j), cells[j].local, from[cells[j].set]);
      }
      else
      {
        for (size_t k = 0; k < sets.size(); k++)
        {
          auto* pid = vtkIdTypeArray::SafeDownCast(sets[k]->GetPointData()->GetGlobalIds());
          for (vtkIdType p = 0; p < sets[k]->GetNumberOfPoints(); p++)
            out->SetTuple(ids ? pid->GetValue(p) : base[k] + p, p, from[k]);
        }
      }
      (cellData ? static_cast<vtkDataSetAttributes*>(grid->GetCellData())
                : static_cast<vtkDataSetAttributes*>(grid->GetPointData()))
        ->AddArray(out);
    }
  }
  return grid;
}

//------------------------------------------------------------------------------
int vtkSTMWriter::RequestData(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector*)
{
  Internals& in = *this->Internal;
  this->SetErrorCode(vtkErrorCode::NoError);
  if (!in.InWrite)
  {
    STMWriterError("vtkSTMWriter writes in Write(), not in Update().");
    in.Reset();
    this->SetErrorCode(vtkErrorCode::UserError);
    return 0;
  }
  vtkInformation* inInfo = inputVector[0]->GetInformationObject(0);
  vtkPointSet* input = vtkPointSet::GetData(inInfo);
  if (in.Parts)
  {
    // A partitioned write: every rank its own part; a rank whose piece is empty at
    // step 0 writes none.  Then every rank learns whether every rank succeeded, so
    // that one failure stops all of them at the same step.
    const size_t step = in.Step;
    int ok = 1;
    const vtkIdType n = input ? input->GetNumberOfPoints() : 0;
    if (step == 0)
      in.NoPart = n == 0;
    if (!in.NoPart)
      ok = this->WriteStep(input) && this->GetErrorCode() == vtkErrorCode::NoError;
    else if (n > 0)
    {
      STMWriterError("Cannot write " << this->FileName << ": the piece of rank " << RankOf()
                                    << " is empty at time step 0 but has " << n
                                    << " points at time step " << step
                                    << " (a part needs the same points at every step).");
      ok = 0;
    }
    else
      in.Step++;
    std::vector<double> all(1, ok);
    ReduceAll(all, vtkCommunicator::MIN_OP);
    if (all[0] == 0)
    {
      if (ok)
        STMWriterError("Cannot write " << this->FileName << ": another rank failed at time step "
                                      << step << " (its message says why).");
      in.Reset();
      this->SetErrorCode(vtkErrorCode::UserError);
      return 0;
    }
    return 1;
  }
  vtkMultiProcessController* ctrl = vtkMultiProcessController::GetGlobalController();
  if (!ctrl || ctrl->GetNumberOfProcesses() < 2)
    return this->WriteStep(input);

  // Under MPI (pvbatch, pvserver): every rank's piece goes to rank 0, which writes the
  // one file; rank 0's outcome goes back to every rank, so that all leave the time
  // loop together.
  vtkSmartPointer<vtkDataObject> mine;
  if (input)
  {
    mine.TakeReference(input->NewInstance());
    mine->ShallowCopy(input);
  }
  else
    mine = vtkSmartPointer<vtkUnstructuredGrid>::New();
  std::vector<vtkSmartPointer<vtkDataObject>> all;
  ctrl->Gather(mine, all, 0);
  int ok = 0;
  if (ctrl->GetLocalProcessId() == 0)
  {
    std::string why;
    bool duplicated = false;
    vtkSmartPointer<vtkUnstructuredGrid> merged = MergePieces(all, why, &duplicated);
    if (!merged)
    {
      STMWriterError("Cannot write " << (this->FileName ? this->FileName : "") << ": time step "
                                    << in.Step << " comes in " << all.size()
                                    << " pieces that cannot be merged: " << why << ".");
      in.Reset();
      this->SetErrorCode(vtkErrorCode::UserError);
    }
    else
    {
      if (duplicated && in.Step == 0)
        vtkWarningMacro("The " << all.size() << " pieces of the input have no global point "
                               "ids: they are written one after the other, with the points "
                               "on their boundaries duplicated.");
      if (input && input->GetInformation()->Has(vtkDataObject::DATA_TIME_STEP()))
        merged->GetInformation()->Set(vtkDataObject::DATA_TIME_STEP(),
          input->GetInformation()->Get(vtkDataObject::DATA_TIME_STEP()));
      ok = this->WriteStep(merged) && this->GetErrorCode() == vtkErrorCode::NoError;
    }
  }
  ctrl->Broadcast(&ok, 1, 0);
  if (!ok)
  {
    in.Reset();
    this->SetErrorCode(vtkErrorCode::UserError);
    return 0;
  }
  if (ctrl->GetLocalProcessId() != 0)
    in.Step++;
  return 1;
}

//------------------------------------------------------------------------------
bool vtkSTMWriter::CollectArrays(vtkPointSet* input, double time, std::string& why)
{
  Internals& in = *this->Internal;
  in.Found.clear();
  const std::set<std::string> dropNames = SplitNames(this->DropArrayNames);
  std::set<std::string> matched;
  std::vector<std::string> problems, dropped;
  std::set<std::string> badNames;
  const std::string at = "time step " + std::to_string(in.Step) + " (t = " + [&] {
    std::ostringstream o;
    o << time;
    return o.str();
  }() + ")";
  for (int cellData = 0; cellData < 2; cellData++)
  {
    vtkDataSetAttributes* attrs = cellData ? static_cast<vtkDataSetAttributes*>(input->GetCellData())
                                           : static_cast<vtkDataSetAttributes*>(input->GetPointData());
    const bool cell = cellData != 0;
    const vtkIdType tuples = cell ? input->GetNumberOfCells() : input->GetNumberOfPoints();
    std::set<std::string> seen;
    for (int i = 0; attrs && i < attrs->GetNumberOfArrays(); i++)
    {
      vtkAbstractArray* a = attrs->GetAbstractArray(i);
      if (!a || IsStructure(a))
        continue;
      if (in.Parts && a == attrs->GetGlobalIds())
        continue; // stored as stm_global_point_ids / stm_global_cell_ids (WriteStep)
      const std::string name = a->GetName() ? a->GetName() : "";
      if (this->DropArrays || dropNames.count(name))
      {
        matched.insert(name);
        dropped.push_back(Describe(cell, a));
        continue;
      }
      vtkDataArray* da = vtkDataArray::SafeDownCast(a);
      stm_dtype dtype = STM_DTYPE_FLOAT64;
      const int nc = a->GetNumberOfComponents();
      std::string problem;
      if (name.empty())
        problem = "has no name (a .stm file stores named arrays)";
      else if (name.size() > STM_ARRAY_MAX_NAME)
        problem = "has a name longer than " + std::to_string(STM_ARRAY_MAX_NAME) + " bytes";
      else if (!seen.insert(name).second)
        problem = "has the name of another " + std::string(cell ? "cell" : "point") + " array";
      else if (!da || !DTypeOf(a->GetDataType(), &dtype))
        problem = std::string("holds ") + a->GetDataTypeAsString() +
          " values (a .stm file stores 8- to 64-bit integers, float and double)";
      else if (nc < 1 || nc > STM_ARRAY_MAX_COMPONENTS)
        problem = "has " + std::to_string(nc) + " components (a .stm file stores 1 to " +
          std::to_string(STM_ARRAY_MAX_COMPONENTS) + "; Extract Component splits it)";
      else if (a->GetNumberOfTuples() != tuples)
        problem = "has " + std::to_string(a->GetNumberOfTuples()) + " tuples for " +
          std::to_string(tuples) + (cell ? " cells" : " points");
      if (!problem.empty())
      {
        problems.push_back(Describe(cell, a) + " " + problem);
        badNames.insert(name.empty() ? "(unnamed)" : name);
        continue;
      }
      Internals::Array rec;
      rec.Name = name;
      rec.Cell = cell;
      rec.VtkType = a->GetDataType();
      rec.DType = dtype;
      rec.Components = nc;
      in.Found.emplace_back(rec, da);
    }
  }
  if (in.Step == 0)
  {
    for (const std::string& n : dropNames)
      if (!matched.count(n))
        problems.push_back("DropArrayNames names " + n +
          ", which time step 0 has neither as a point nor as a cell array");
    const char* props[2] = { "ArrayBounds", "ArrayRmsTargets" };
    const char* lists[2] = { this->ArrayBounds, this->ArrayRmsTargets };
    for (int p = 0; p < 2; p++)
    {
      std::map<std::string, double> bounds;
      std::string bad;
      if (!ParseBounds(lists[p], bounds, bad, props[p]))
        problems.push_back(bad);
      for (const auto& b : bounds)
      {
        bool isFloat = false, stored = false;
        for (const auto& f : in.Found)
          if (f.first.Name == b.first)
          {
            stored = true;
            isFloat = isFloat || f.first.DType == STM_DTYPE_FLOAT32 || f.first.DType == STM_DTYPE_FLOAT64;
          }
        if (!stored)
          problems.push_back(std::string(props[p]) + " names " + b.first +
            ", which is not an array stored");
        else if (!isFloat)
          problems.push_back(std::string(props[p]) + " names " + b.first +
            ", an integer array (integer arrays are stored exactly)");
      }
    }
  }
  else
  {
    // The arrays of step 0, in their order, with the same type and components.
    std::vector<std::pair<Internals::Array, vtkDataArray*>> ordered;
    std::vector<bool> used(in.Found.size(), false);
    for (const Internals::Array& a : in.Arrays)
    {
      size_t j = 0;
      while (j < in.Found.size() && !(in.Found[j].first.Cell == a.Cell && in.Found[j].first.Name == a.Name))
        j++;
      const std::string what = std::string(a.Cell ? "cell" : "point") + " array " + a.Name;
      if (j == in.Found.size())
      {
        if (!badNames.count(a.Name))
          problems.push_back("no " + what + ", which time step 0 has (a .stm file stores an "
                             "array at every time step)");
        badNames.insert(a.Name);
        continue;
      }
      used[j] = true;
      Internals::Array now = in.Found[j].first;
      if (now.Components != a.Components || now.DType != a.DType)
      {
        problems.push_back(Describe(a.Cell, in.Found[j].second) + " where time step 0 has " +
          stm_dtype_name_or(a.DType) + ", " + std::to_string(a.Components) +
          " components (a .stm file keeps an array's type and components)");
        badNames.insert(a.Name);
        continue;
      }
      now.Index = a.Index;
      now.Static = a.Static;
      now.VtkType = a.VtkType; // converted to step 0's type if it differs
      ordered.emplace_back(now, in.Found[j].second);
    }
    for (size_t j = 0; j < in.Found.size(); j++)
      if (!used[j])
      {
        problems.push_back(Describe(in.Found[j].first.Cell, in.Found[j].second) +
          ", which time step 0 has not (a .stm file stores an array at every time step)");
        badNames.insert(in.Found[j].first.Name);
      }
    in.Found.swap(ordered);
  }
  if (problems.empty())
  {
    if (in.Step == 0 && !dropped.empty() && !in.PrePass)
    {
      std::string list;
      for (const std::string& d : dropped)
        list += (list.empty() ? "" : ", ") + d;
      vtkWarningMacro("Writing " << in.Path << " without " << list << " ("
                                 << (this->DropArrays ? "DropArrays is on" : "DropArrayNames")
                                 << ").");
    }
    return true;
  }
  why = at + ": ";
  for (size_t i = 0; i < problems.size(); i++)
    why += (i ? "; " : "") + problems[i];
  std::string names;
  for (const std::string& n : badNames)
    names += (names.empty() ? "" : ",") + n;
  why += ".";
  if (!names.empty())
    why += "  Leave " + std::string(badNames.size() == 1 ? "it" : "them") +
      " out with DropArrayNames=" + names + " (or DropArrays to leave out every array).";
  return false;
}

//------------------------------------------------------------------------------
int vtkSTMWriter::WriteStep(vtkPointSet* input)
{
  Internals& in = *this->Internal;
  // On any failure: stop the time loop, drop the encoder (and its partial file).
  auto fail = [&]() {
    in.Reset();
    this->SetErrorCode(vtkErrorCode::UserError);
    return 0;
  };
  if (!input)
  {
    STMWriterError("The input is not a vtkPointSet (unstructured grid or polydata).");
    return fail();
  }
  if (!this->FileName || !*this->FileName)
  {
    STMWriterError("No file name set.");
    return fail();
  }
  const size_t numSteps = in.Times.empty() ? 1 : in.Times.size();
  double time = 0;
  if (!in.Times.empty())
    time = in.Times[in.Step];
  else if (input->GetInformation()->Has(vtkDataObject::DATA_TIME_STEP()))
    time = input->GetInformation()->Get(vtkDataObject::DATA_TIME_STEP());

  const vtkIdType numPoints = input->GetNumberOfPoints();
  // The arrays of this step that are to be stored (every step: an array may appear
  // in some steps only); their problems are all named in one message.
  std::vector<std::pair<Internals::Array, vtkDataArray*>>& found = in.Found;
  {
    std::string why;
    if (!this->CollectArrays(input, time, why))
    {
      STMWriterError("Cannot write " << in.Path << ": " << why);
      return fail();
    }
  }
  if (in.PrePass)
  {
    // ArrayRangeOfAllSteps: measure the float arrays, encode nothing yet.
    if (in.Step == 0)
    {
      in.Arrays.clear();
      for (const auto& f : found)
        in.Arrays.push_back(f.first);
      for (int c = 0; c < 2; c++)
      {
        vtkDataArray* gid = GlobalIdsOf(input, c != 0);
        in.StoreIds[c] = in.Parts && gid && gid->GetDataType() != VTK_FLOAT &&
          gid->GetDataType() != VTK_DOUBLE;
      }
    }
    if (in.Parts && numPoints > 0)
    {
      // A partitioned write: the bounds of every step, for the shared reference extent.
      double b[6];
      input->GetPoints()->GetBounds(b);
      for (int k = 0; k < 3; k++)
      {
        in.Box[2 * k] = std::min(in.Box[2 * k], b[2 * k]);
        in.Box[2 * k + 1] = std::max(in.Box[2 * k + 1], b[2 * k + 1]);
      }
    }
    for (size_t i = 0; this->DetectStaticArrays && i < found.size(); i++)
    {
      // Values in step 0's type and layout, compared byte for byte with step 0's.
      const Internals::Array& a = in.Arrays[i];
      const auto key = std::make_pair(a.Cell, a.Name);
      vtkSmartPointer<vtkDataArray> v = found[i].second;
      if (!v->HasStandardMemoryLayout() || v->GetDataType() != a.VtkType || in.Step == 0)
      {
        vtkSmartPointer<vtkDataArray> copy;
        copy.TakeReference(vtkDataArray::CreateDataArray(a.VtkType));
        copy->DeepCopy(v);
        v = copy;
      }
      if (in.Step == 0)
        in.First[key] = v;
      else if (!in.Varies.count(key))
      {
        vtkDataArray* first = in.First[key];
        const size_t bytes = static_cast<size_t>(first->GetNumberOfValues()) *
          static_cast<size_t>(first->GetDataTypeSize());
        if (v->GetNumberOfValues() != first->GetNumberOfValues() ||
          std::memcmp(v->GetVoidPointer(0), first->GetVoidPointer(0), bytes) != 0)
          in.Varies.insert(key);
      }
    }
    for (const auto& f : found)
    {
      if (f.first.DType != STM_DTYPE_FLOAT32 && f.first.DType != STM_DTYPE_FLOAT64)
        continue;
      auto key = std::make_pair(f.first.Cell, f.first.Name);
      auto it = in.Ranges.find(key);
      if (it == in.Ranges.end())
        it = in.Ranges.emplace(key, std::make_pair(1e308, -1e308)).first;
      for (int k = 0; k < f.first.Components; k++)
      {
        double r[2];
        f.second->GetFiniteRange(r, k);
        if (r[0] <= r[1])
        {
          it->second.first = std::min(it->second.first, r[0]);
          it->second.second = std::max(it->second.second, r[1]);
        }
      }
    }
    in.Step++;
    return 1;
  }
  if (in.Step == 0)
  {
    if (numPoints == 0)
    {
      STMWriterError("The input has no points.");
      return fail();
    }
    std::string why;
    if (!GatherCells(input, in.Cells, why))
    {
      STMWriterError("Cannot write " << in.Path << ": " << why << ".");
      return fail();
    }
    in.NumPoints = numPoints;
    stm_status st = stm_encoder_create(&in.Encoder, nullptr);
    struct
    {
      stm_param param;
      double value;
    } params[] = { { STM_PARAM_CODEC, double(this->Codec) }, { STM_PARAM_MODE, double(this->Mode) },
      { STM_PARAM_TARGET_KG, this->TargetKG }, { STM_PARAM_TARGET_MOTION, this->TargetMotion },
      { STM_PARAM_TARGET_STED, this->TargetSTED },
      { STM_PARAM_TARGET_NORMAL, this->TargetNormal },
      { STM_PARAM_TARGET_NORMAL_P95, this->TargetNormalP95 },
      { STM_PARAM_REORDER, double(this->Reorder) },
      { STM_PARAM_MAX_ERROR, this->MaxError }, { STM_PARAM_MAX_ERROR_REL, this->MaxErrorRel },
      { STM_PARAM_REFERENCE_EXTENT,
        this->ReferenceExtent > 0 || !in.Parts ? this->ReferenceExtent : in.SharedExtent },
      { STM_PARAM_OMEGA, this->Omega }, { STM_PARAM_QUANT_BITS, double(this->QuantBits) },
      { STM_PARAM_BLOCK_FRAMES, double(this->BlockFrames) },
      { STM_PARAM_GROUPS, double(this->Groups) }, { STM_PARAM_GAMMA_MAX, double(this->GammaMax) } };
    for (size_t i = 0; st == STM_OK && i < sizeof params / sizeof params[0]; i++)
    {
      st = stm_encoder_set_param(in.Encoder, params[i].param, params[i].value);
      if (st != STM_OK)
      {
        STMWriterError("Invalid " << stm_param_name(params[i].param) << " = " << params[i].value
                                 << ": " << stm_encoder_error_detail(in.Encoder));
        return fail();
      }
    }
    if (st == STM_OK)
    {
      const size_t numCells = in.Cells.Types.size();
      st = stm_encoder_set_mesh(in.Encoder, static_cast<uint32_t>(numPoints), numCells,
        numCells ? in.Cells.Types.data() : nullptr, numCells ? in.Cells.Offsets.data() : nullptr,
        numCells ? in.Cells.Connectivity.data() : nullptr);
    }
    std::map<std::string, double> bounds, rmsTargets;
    {
      std::string ignored; // checked by CollectArrays
      ParseBounds(this->ArrayBounds, bounds, ignored);
      ParseBounds(this->ArrayRmsTargets, rmsTargets, ignored, "ArrayRmsTargets");
    }
    for (size_t i = 0; st == STM_OK && i < found.size(); i++)
    {
      Internals::Array& a = found[i].first;
      const auto key = std::make_pair(a.Cell, a.Name);
      a.Static = this->DetectStaticArrays && in.First.count(key) && !in.Varies.count(key);
      st = stm_encoder_add_array(in.Encoder, a.Name.c_str(), a.Cell ? STM_CELL_DATA : STM_POINT_DATA,
        a.DType, static_cast<uint32_t>(a.Components), a.Static ? STM_ARRAY_STATIC : 0, &a.Index);
      const bool isFloat = a.DType == STM_DTYPE_FLOAT32 || a.DType == STM_DTYPE_FLOAT64;
      const auto own = bounds.find(a.Name);
      const double rel = own != bounds.end() ? own->second : this->ArrayErrorRel;
      // The reference: the whole series' range when the first pass measured it, else
      // 0, which makes libstm take the range of this first step.
      double reference = 0;
      const auto range = in.Ranges.find(std::make_pair(a.Cell, a.Name));
      if (range != in.Ranges.end() && range->second.second > range->second.first)
        reference = range->second.second - range->second.first;
      if (st == STM_OK && isFloat && rel > 0)
        st = stm_encoder_set_array_bound(in.Encoder, a.Index, 0, rel, reference);
      // An RMS target (ArrayRmsTargets' own, else ArrayRmsRel), unless ArrayBounds asks
      // for this array exactly (NAME=0).
      const auto ownRms = rmsTargets.find(a.Name);
      const double rms = ownRms != rmsTargets.end() ? ownRms->second : this->ArrayRmsRel;
      if (st == STM_OK && isFloat && rms > 0 && !(own != bounds.end() && own->second == 0))
        st = stm_encoder_set_array_target_rms(in.Encoder, a.Index, 0, rms, reference);
      if (st != STM_OK)
      {
        STMWriterError("Cannot write " << in.Path << ": cannot store "
                                      << Describe(a.Cell, found[i].second) << ": "
                                      << stm_status_string(st) << " ("
                                      << stm_encoder_error_detail(in.Encoder) << ")");
        return fail();
      }
      in.Arrays.push_back(a);
    }
    for (int c = 0; c < 2 && st == STM_OK; c++)
    {
      // The pieces' global ids (a partitioned write): the part's points and cells in
      // the whole dataset, stored exactly, once.
      if (!in.StoreIds[c])
        continue;
      st = stm_encoder_add_array(in.Encoder, c ? "stm_global_cell_ids" : "stm_global_point_ids",
        c ? STM_CELL_DATA : STM_POINT_DATA, STM_DTYPE_INT64, 1, STM_ARRAY_STATIC, &in.IdsIndex[c]);
      if (st != STM_OK)
      {
        STMWriterError("Cannot write " << in.Path << ": cannot store the global "
                                      << (c ? "cell" : "point") << " ids: "
                                      << stm_status_string(st) << " ("
                                      << stm_encoder_error_detail(in.Encoder) << ")");
        return fail();
      }
    }
    if (st == STM_OK && in.Parts)
    {
      const std::string dir = vtksys::SystemTools::GetFilenamePath(in.Path);
      if (!dir.empty() && !vtksys::SystemTools::MakeDirectory(dir))
      {
        STMWriterError("Cannot write " << in.Path << ": cannot make the directory " << dir
                                      << " of the parts.");
        return fail();
      }
    }
    if (st == STM_OK)
      st = stm_encoder_open_file(in.Encoder, in.Path.c_str());
    if (st != STM_OK)
    {
      STMWriterError("Cannot write " << in.Path << ": " << stm_status_string(st) << " ("
                                    << (in.Encoder ? stm_encoder_error_detail(in.Encoder) : "")
                                    << ")");
      return fail();
    }
  }
  else
  {
    CellLayout cells;
    std::string why;
    if (numPoints != in.NumPoints)
    {
      why = std::to_string(numPoints) + " points where step 0 has " + std::to_string(in.NumPoints);
    }
    else if (!GatherCells(input, cells, why))
    {
      // why says which cell libstm cannot store
    }
    else if (cells.Types.size() != in.Cells.Types.size())
    {
      why = std::to_string(cells.Types.size()) + " cells where step 0 has " +
        std::to_string(in.Cells.Types.size());
    }
    else if (!(cells == in.Cells))
    {
      why = "the same number of cells as step 0 but not the same cells";
    }
    if (!why.empty())
    {
      STMWriterError("Cannot write " << in.Path << ": the connectivity changes at time step "
                                    << in.Step << " (t = " << time << "): " << why
                                    << ".  A .stm file needs the same points and cells in "
                                       "every time step.");
      return fail();
    }
  }

  for (int c = 0; c < 2; c++)
  {
    // The global ids are pushed once; a piece whose ids change would be misread.
    if (!in.StoreIds[c])
      continue;
    vtkDataArray* gid = GlobalIdsOf(input, c != 0);
    std::vector<int64_t> ids(gid ? static_cast<size_t>(gid->GetNumberOfTuples()) : 0);
    for (size_t i = 0; i < ids.size(); i++)
      ids[i] = static_cast<int64_t>(gid->GetTuple1(static_cast<vtkIdType>(i)));
    const char* what = c ? "cell" : "point";
    if (in.Step == 0)
    {
      in.Ids[c] = ids;
      const stm_status ist = stm_encoder_push_array(in.Encoder, in.IdsIndex[c], in.Ids[c].data(), 1);
      if (ist != STM_OK)
      {
        STMWriterError("Cannot write the global " << what << " ids to " << in.Path << ": "
                                                 << stm_status_string(ist) << " ("
                                                 << stm_encoder_error_detail(in.Encoder) << ")");
        return fail();
      }
    }
    else if (!gid || ids != in.Ids[c])
    {
      STMWriterError("Cannot write " << in.Path << ": the piece's global " << what
                                    << " ids change at time step " << in.Step
                                    << " (a part stores them once).");
      return fail();
    }
  }

  // The arrays' values of this frame, before its positions (stm.h), in their dtype.
  for (size_t i = 0; i < found.size(); i++)
  {
    const Internals::Array& a = in.Arrays[i];
    if (a.Static && in.Step > 0)
      continue; // pushed once, at step 0 (the first pass found it the same at every step)
    vtkDataArray* src = found[i].second;
    vtkSmartPointer<vtkDataArray> copy;
    if (!src->HasStandardMemoryLayout() || src->GetDataType() != a.VtkType)
    {
      copy.TakeReference(vtkDataArray::CreateDataArray(a.VtkType));
      copy->DeepCopy(src);
      src = copy;
    }
    const stm_status ast = stm_encoder_push_array(in.Encoder, a.Index, src->GetVoidPointer(0), 1);
    if (ast != STM_OK)
    {
      STMWriterError("Cannot write time step " << in.Step << " of " << Describe(a.Cell, src)
                                              << " to " << in.Path << ": "
                                              << stm_status_string(ast) << " ("
                                              << stm_encoder_error_detail(in.Encoder) << ")");
      return fail();
    }
  }

  // Points in their own precision, vertex-major: float points as float32, double
  // points (and any other type, converted without loss) as float64, so that a body
  // far from the origin is not rounded to float before libstm places it.  The input's
  // own array when it already has that layout.
  vtkPoints* pts = input->GetPoints();
  vtkDataArray* data = pts->GetData();
  const bool asFloat = pts->GetDataType() == VTK_FLOAT;
  const bool direct = data->HasStandardMemoryLayout() &&
    (pts->GetDataType() == VTK_FLOAT || pts->GetDataType() == VTK_DOUBLE);
  stm_status st;
  if (asFloat)
  {
    const float* xyz = nullptr;
    if (direct)
    {
      xyz = static_cast<const float*>(data->GetVoidPointer(0));
    }
    else
    {
      in.Frame.resize(3 * static_cast<size_t>(numPoints));
      double p[3];
      for (vtkIdType i = 0; i < numPoints; i++)
      {
        pts->GetPoint(i, p);
        for (int k = 0; k < 3; k++)
          in.Frame[3 * i + k] = static_cast<float>(p[k]);
      }
      xyz = in.Frame.data();
    }
    st = stm_encoder_push_frames(in.Encoder, xyz, 1, &time);
  }
  else
  {
    const double* xyz = nullptr;
    if (direct)
    {
      xyz = static_cast<const double*>(data->GetVoidPointer(0));
    }
    else
    {
      in.Frame64.resize(3 * static_cast<size_t>(numPoints));
      for (vtkIdType i = 0; i < numPoints; i++)
        pts->GetPoint(i, &in.Frame64[3 * static_cast<size_t>(i)]);
      xyz = in.Frame64.data();
    }
    st = stm_encoder_push_frames_f64(in.Encoder, xyz, 1, &time);
  }
  if (st != STM_OK)
  {
    STMWriterError("Cannot write time step " << in.Step << " to " << in.Path << ": "
                                            << stm_status_string(st) << " ("
                                            << stm_encoder_error_detail(in.Encoder) << ")");
    return fail();
  }

  in.Step++;
  this->UpdateProgress(static_cast<double>(in.Step) / static_cast<double>(numSteps));
  return 1;
}

//------------------------------------------------------------------------------
int vtkSTMWriter::Write()
{
  this->Internal->LastWriteError.clear();
  this->LastWriteOK = 0;
  OneBlasThread oneBlasThread; // the same file whatever the cores (above)
  const int ok = this->WriteAll();
  this->LastWriteOK = ok ? 1 : 0;
  return ok;
}

//------------------------------------------------------------------------------
const char* vtkSTMWriter::GetLastWriteError() const
{
  return this->Internal->LastWriteError.c_str();
}

//------------------------------------------------------------------------------
void vtkSTMWriter::ReportError(const std::string& message)
{
  std::string& all = this->Internal->LastWriteError;
  if (!all.empty())
    all += "\n";
  all += message;
  vtkErrorMacro(<< message);
}

//------------------------------------------------------------------------------
int vtkSTMWriter::WriteAll()
{
  Internals& in = *this->Internal;
  if (this->GetNumberOfInputConnections(0) < 1)
  {
    STMWriterError("No input.");
    return 0;
  }
  in.Reset();
  this->FramesWritten = 0;
  in.Report.clear();
  in.ReportText.clear();
  this->LastKGPercent = this->LastMaxError = this->LastMotionPercent =
    std::numeric_limits<double>::quiet_NaN();
  this->LastMissedTargets = 0;
  this->SetErrorCode(vtkErrorCode::NoError);
  this->Modified();
  this->UpdateInformation(); // RequestInformation: the input's time steps
  const size_t numSteps = in.Times.empty() ? 1 : in.Times.size();
  in.InWrite = true;
  in.Ranges.clear();
  in.First.clear();
  in.Varies.clear();
  in.Parts = IsIndexName(this->FileName);
  in.Path = !this->FileName ? std::string() : in.Parts ? PartPath(this->FileName, RankOf()) : this->FileName;
  in.NoPart = in.Complete = in.StoreIds[0] = in.StoreIds[1] = false;
  in.SharedExtent = 0;
  for (int k = 0; k < 6; k++)
    in.Box[k] = k % 2 ? -1e308 : 1e308;
  // A partitioned write always takes the first pass: the ranks agree on the parts'
  // reference extent and arrays from it.
  const bool rangePass = in.Parts || this->DetectStaticArrays || (this->ArrayRangeOfAllSteps &&
    (this->ArrayErrorRel > 0 || this->ArrayRmsRel > 0 ||
      (this->ArrayBounds && *this->ArrayBounds) || (this->ArrayRmsTargets && *this->ArrayRmsTargets)));
  for (int pass = rangePass ? 0 : 1; pass < 2 && this->GetErrorCode() == vtkErrorCode::NoError; pass++)
  {
  if (pass == 1 && in.Parts)
  {
    std::string why;
    if (!this->ShareFirstPass(why))
    {
      STMWriterError("Cannot write " << this->FileName << ": " << why);
      in.Reset();
      this->SetErrorCode(vtkErrorCode::UserError);
      break;
    }
  }
  in.PrePass = pass == 0;
  in.Step = 0;
  in.Arrays.clear();
  if (pass == 1)
    for (auto& f : in.First)
      f.second = nullptr; // only the names are needed now
  while (in.Step < numSteps)
  {
    const size_t step = in.Step;
    this->Modified(); // a writer has no output to mark out of date: force RequestData
    this->UpdateWholeExtent();
    if (this->GetErrorCode() != vtkErrorCode::NoError)
    {
      break; // RequestData said why and dropped the encoder
    }
    if (in.Step == step)
    {
      STMWriterError("Cannot write " << (this->FileName ? this->FileName : "")
                                    << ": the input failed to produce time step " << step
                                    << (in.Times.empty() ? "" : " (t = ")
                                    << (in.Times.empty() ? 0.0 : in.Times[step])
                                    << (in.Times.empty() ? "" : ")") << ".");
      in.Reset();
      this->SetErrorCode(vtkErrorCode::UserError);
      break;
    }
  }
  }
  in.PrePass = false;
  in.InWrite = false;
  if (this->GetErrorCode() != vtkErrorCode::NoError)
    return 0;
  if (in.Parts)
    return this->FinishParts(numSteps);
  vtkMultiProcessController* ctrl = vtkMultiProcessController::GetGlobalController();
  if (!ctrl || ctrl->GetNumberOfProcesses() < 2)
    return this->FinishWrite(numSteps);
  // Rank 0 holds the encoder; every rank returns its outcome and figures.
  double result[6] = { 0, 0, 0, 0, 0, 0 };
  if (ctrl->GetLocalProcessId() == 0)
  {
    result[0] = this->FinishWrite(numSteps);
    result[1] = static_cast<double>(this->FramesWritten);
    result[2] = this->LastKGPercent;
    result[3] = this->LastMaxError;
    result[4] = this->LastMotionPercent;
    result[5] = this->LastMissedTargets;
  }
  ctrl->Broadcast(result, 6, 0);
  this->FramesWritten = static_cast<vtkIdType>(result[1]);
  this->LastKGPercent = result[2];
  this->LastMaxError = result[3];
  this->LastMotionPercent = result[4];
  this->LastMissedTargets = static_cast<int>(result[5]);
  if (result[0] == 0)
    this->SetErrorCode(vtkErrorCode::UserError);
  return result[0] != 0 ? 1 : 0;
}

//------------------------------------------------------------------------------
bool vtkSTMWriter::ShareFirstPass(std::string& why)
{
  Internals& in = *this->Internal;
  const double big = 1e308;
  const bool mine = !in.NoPart;
  // First, fixed sizes: whether any rank has a piece, how many arrays the pieces
  // have and what they are (a signature that must be the same on every piece).
  std::string sig;
  for (const Internals::Array& a : in.Arrays)
    sig += std::string(a.Cell ? "cell " : "point ") + a.Name + " " + stm_dtype_name_or(a.DType) +
      " " + std::to_string(a.Components) + "\n";
  const double h = Signature(sig), n = static_cast<double>(in.Arrays.size());
  std::vector<double> lo{ mine ? h : big, mine ? n : big, mine ? 0.0 : 1.0 };
  std::vector<double> hi{ mine ? h : -big, mine ? n : -big };
  ReduceAll(lo, vtkCommunicator::MIN_OP);
  ReduceAll(hi, vtkCommunicator::MAX_OP);
  if (lo[2] == 1)
  {
    why = "the input has no points.";
    return false;
  }
  if (lo[0] != hi[0] || lo[1] != hi[1])
  {
    std::string list = sig.empty() ? "none\n" : sig;
    std::replace(list.begin(), list.end(), '\n', ';');
    list.pop_back();
    why = "the pieces of the ranks do not have the same point and cell arrays (the piece of rank " +
      std::to_string(RankOf()) + " has: " + (mine ? list : std::string("no points")) +
      "); the parts of one dataset need the same arrays.";
    return false;
  }
  // Then per array and for the points: the ranges over every piece and step, whether
  // the array changes anywhere, and whether every piece has global point and cell ids:
  // mins and maxs hold [point ids?, cell ids?, the box (3), the ranges (na)], maxs then
  // whether each array varies (na).
  const size_t na = static_cast<size_t>(hi[1]);
  std::vector<double> mins(5 + na, big), maxs(5 + 2 * na, -big);
  if (mine)
  {
    for (int c = 0; c < 2; c++)
      mins[c] = maxs[c] = in.StoreIds[c] ? 1 : 0;
    for (int k = 0; k < 3; k++)
    {
      mins[2 + k] = in.Box[2 * k];
      maxs[2 + k] = in.Box[2 * k + 1];
    }
    for (size_t i = 0; i < na; i++)
    {
      const auto key = std::make_pair(in.Arrays[i].Cell, in.Arrays[i].Name);
      const auto r = in.Ranges.find(key);
      if (r != in.Ranges.end())
      {
        mins[5 + i] = r->second.first;
        maxs[5 + i] = r->second.second;
      }
      maxs[5 + na + i] = in.Varies.count(key) ? 1 : 0;
    }
  }
  std::vector<double> pieces(1, mine ? 1.0 : 0.0);
  ReduceAll(mins, vtkCommunicator::MIN_OP);
  ReduceAll(maxs, vtkCommunicator::MAX_OP);
  ReduceAll(pieces, vtkCommunicator::SUM_OP);
  double d2 = 0;
  for (int k = 0; k < 3; k++)
  {
    const double e = maxs[2 + k] - mins[2 + k];
    if (e > 0)
      d2 += e * e;
  }
  in.SharedExtent = std::isfinite(d2) ? std::sqrt(d2) : 0;
  in.StoreIds[0] = mins[0] == 1;
  in.StoreIds[1] = mins[1] == 1;
  if (!in.StoreIds[0] && pieces[0] > 1 && RankOf() == 0)
    vtkWarningMacro("Writing " << this->FileName << " in " << pieces[0] << " parts without global "
                               << "point ids ("
                               << (maxs[0] == 1 ? "some pieces have none" : "the pieces have none")
                               << "): the points on the boundaries between parts read back "
                                  "duplicated.");
  if (!in.StoreIds[1] && maxs[1] == 1 && RankOf() == 0)
    vtkWarningMacro("Writing " << this->FileName << " without the global cell ids that some "
                               << "pieces have and some not: the parts keep their cells in "
                                  "their pieces' order.");
  for (size_t i = 0; mine && i < na; i++)
  {
    const auto key = std::make_pair(in.Arrays[i].Cell, in.Arrays[i].Name);
    if (mins[5 + i] <= maxs[5 + i])
      in.Ranges[key] = std::make_pair(mins[5 + i], maxs[5 + i]);
    if (maxs[5 + na + i] > 0)
      in.Varies.insert(key);
  }
  return true;
}

//------------------------------------------------------------------------------
int vtkSTMWriter::FinishParts(size_t numSteps)
{
  Internals& in = *this->Internal;
  vtkMultiProcessController* ctrl = Parallel();
  const int ranks = ctrl ? ctrl->GetNumberOfProcesses() : 1, rank = RankOf();
  // The part's counts, before FinishWrite resets the encoder's state.
  const std::vector<double> mineCounts{ in.NoPart ? -1.0 : static_cast<double>(in.NumPoints),
    in.NoPart ? -1.0 : static_cast<double>(in.Cells.Types.size()) };
  int ok = 1;
  if (!in.NoPart)
    ok = this->FinishWrite(numSteps);
  else
    in.Reset();

  // Every part complete?  The figures: the worst part's; the stored arrays' bytes
  // and values summed over the parts, their errors the largest.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto orLow = [](double v) { return std::isnan(v) ? -1e308 : v; };
  std::vector<double> lo{ static_cast<double>(ok), in.NoPart || in.Complete ? 1.0 : 0.0 };
  std::vector<double> hi{ orLow(this->LastKGPercent), orLow(this->LastMaxError),
    orLow(this->LastMotionPercent), static_cast<double>(in.Report.size()) };
  ReduceAll(lo, vtkCommunicator::MIN_OP);
  ReduceAll(hi, vtkCommunicator::MAX_OP);
  int missed = this->LastMissedTargets, allMissed = missed;
  if (ctrl)
    ctrl->AllReduce(&missed, &allMissed, 1, vtkCommunicator::BITWISE_OR_OP);
  const size_t nr = static_cast<size_t>(hi[3]);
  std::vector<double> sums(2 * nr, 0), worst(2 * nr, -1e308);
  if (in.Report.size() == nr)
    for (size_t i = 0; i < nr; i++)
    {
      sums[2 * i] = static_cast<double>(in.Report[i].Stats.bytes);
      sums[2 * i + 1] = static_cast<double>(in.Report[i].Stats.num_values);
      worst[2 * i] = in.Report[i].Stats.max_error;
      worst[2 * i + 1] = in.Report[i].Stats.bound;
    }
  ReduceAll(sums, vtkCommunicator::SUM_OP);
  ReduceAll(worst, vtkCommunicator::MAX_OP);
  this->LastKGPercent = hi[0] > -1e308 ? hi[0] : nan;
  this->LastMaxError = hi[1] > -1e308 ? hi[1] : nan;
  this->LastMotionPercent = hi[2] > -1e308 ? hi[2] : nan;
  this->LastMissedTargets = allMissed;
  if (in.Report.size() == nr)
  {
    in.ReportText.clear();
    for (size_t i = 0; i < nr; i++)
    {
      Internals::Stored& r = in.Report[i];
      r.Stats.bytes = static_cast<uint64_t>(sums[2 * i]);
      r.Stats.num_values = static_cast<uint64_t>(sums[2 * i + 1]);
      r.Stats.max_error = worst[2 * i];
      r.Stats.bound = worst[2 * i + 1];
      in.ReportText += r.Line();
    }
  }

  // The index, by rank 0, when every part is complete: the parts' counts gathered,
  // written to a temporary file and renamed, so that no index exists unless every
  // part it lists does.
  const bool complete = lo[1] == 1;
  std::vector<double> counts(2 * static_cast<size_t>(ranks));
  if (ctrl)
    ctrl->Gather(mineCounts.data(), counts.data(), 2, 0);
  else
    counts = mineCounts;
  int indexOk = 0;
  std::string indexWhy;
  if (rank == 0 && complete)
  {
    const std::string tmp = std::string(this->FileName) + ".partial";
    {
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      size_t parts = 0;
      for (int r = 0; r < ranks; r++)
        parts += counts[2 * static_cast<size_t>(r)] >= 0 ? 1 : 0;
      out << "# libstm partitioned dataset (docs/format.md, \"Partitioned datasets\")\n"
          << "pstm 1\nparts " << parts << "\n";
      for (int r = 0; r < ranks; r++)
        if (counts[2 * static_cast<size_t>(r)] >= 0)
          out << "part " << static_cast<long long>(counts[2 * static_cast<size_t>(r)]) << " "
              << static_cast<long long>(counts[2 * static_cast<size_t>(r) + 1]) << " "
              << PartEntry(this->FileName, r)
              << "\n";
      out.flush();
      indexOk = out.good() ? 1 : 0;
    }
    if (indexOk && std::rename(tmp.c_str(), this->FileName) != 0)
      indexOk = 0;
    if (!indexOk)
    {
      vtksys::SystemTools::RemoveFile(tmp);
      indexWhy = "cannot write the index " + tmp + " or rename it";
    }
  }
  if (ctrl)
    ctrl->Broadcast(&indexOk, 1, 0);
  else if (!complete)
    indexOk = 0;
  if (!indexOk)
  {
    // No index: the parts go too (nothing half-written that looks like a dataset).
    if (in.Complete)
      vtksys::SystemTools::RemoveFile(in.Path);
    if (rank == 0)
      STMWriterError("Cannot write " << this->FileName << ": "
                                    << (!complete ? "a part could not be written (its rank's "
                                                    "message says why); every part is removed"
                                                  : indexWhy)
                                    << ".");
    this->FramesWritten = 0;
    this->SetErrorCode(vtkErrorCode::UserError);
    return 0;
  }
  this->FramesWritten = static_cast<vtkIdType>(numSteps);
  if (lo[0] == 0)
  {
    // Complete parts, an index, but a promise missed (or another error) on a part.
    if (ok && rank == 0)
      STMWriterError("Wrote " << this->FileName << ", but a part misses its promise or failed "
                                                  "to finish (its rank's message says which).");
    this->SetErrorCode(vtkErrorCode::UserError);
    return 0;
  }
  return 1;
}

//------------------------------------------------------------------------------
int vtkSTMWriter::FinishWrite(size_t numSteps)
{
  Internals& in = *this->Internal;
  stm_status st = stm_encoder_finish(in.Encoder);
  if (st == STM_OK || st == STM_WARNING_TARGET_MISSED)
  {
    stm_error_stats stats;
    if (stm_encoder_stats(in.Encoder, &stats) == STM_OK)
    {
      this->LastKGPercent = stats.kg_percent;
      this->LastMaxError = stats.max_error;
      this->LastMotionPercent = stats.motion_percent;
      this->LastMissedTargets = static_cast<int>(stats.missed);
    }
    in.Complete = true;
    for (const Internals::Array& a : in.Arrays)
    {
      Internals::Stored rec{ a.Cell ? 1 : 0, a.Name, stm_array_stats{},
        "(" + stm_dtype_name_or(a.DType) + ", " + std::to_string(a.Components) +
          (a.Components == 1 ? " component" : " components") +
          (a.Static ? ", static)" : ")") };
      if (stm_encoder_array_stats(in.Encoder, a.Index, &rec.Stats) != STM_OK)
        continue;
      in.ReportText += rec.Line();
      in.Report.push_back(rec);
    }
    for (int c = 0; c < 2; c++)
    {
      Internals::Stored ids{ c, c ? "stm_global_cell_ids" : "stm_global_point_ids",
        stm_array_stats{}, "(int64, 1 component, static)" };
      if (in.StoreIds[c] && stm_encoder_array_stats(in.Encoder, in.IdsIndex[c], &ids.Stats) == STM_OK)
      {
        in.ReportText += ids.Line();
        in.Report.push_back(ids);
      }
    }
  }
  if (st == STM_WARNING_TARGET_MISSED)
  {
    // The file is complete and valid, but it does not keep a promise its parameters
    // make: never a silent success.  The file stays, so that it can be inspected
    // (vtkSTMReader shows the same figures as field data).
    this->FramesWritten = static_cast<vtkIdType>(numSteps);
    if (this->AcceptMissedTarget)
    {
      vtkWarningMacro("Wrote " << in.Path << " (complete and readable; accepted, "
                               "AcceptMissedTarget is on), but it does not keep its promise: "
                               << stm_encoder_error_detail(in.Encoder));
      in.Reset();
      return 1;
    }
    STMWriterError("Wrote " << in.Path << " (complete and readable), but it does "
                           "not keep its promise: " << stm_encoder_error_detail(in.Encoder)
                           << ".  Loosen the target, or set AcceptMissedTarget to accept "
                              "such a file.");
    in.Reset();
    this->SetErrorCode(vtkErrorCode::UserError);
    return 0;
  }
  if (st != STM_OK)
  {
    STMWriterError("Cannot finish " << in.Path << ": " << stm_status_string(st) << " ("
                                   << stm_encoder_error_detail(in.Encoder) << ")");
    in.Reset();
    this->SetErrorCode(vtkErrorCode::UserError);
    return 0;
  }
  this->FramesWritten = static_cast<vtkIdType>(numSteps);
  in.Reset();
  return 1;
}

//------------------------------------------------------------------------------
int vtkSTMWriter::GetNumberOfStoredArrays() const
{
  return static_cast<int>(this->Internal->Report.size());
}

#define STM_STORED(i, expr, none)                                                          \
  ((i) >= 0 && static_cast<size_t>(i) < this->Internal->Report.size()                      \
      ? (this->Internal->Report[static_cast<size_t>(i)].expr)                               \
      : (none))

int vtkSTMWriter::GetStoredArrayAssociation(int i) const
{
  return STM_STORED(i, Association, -1);
}

const char* vtkSTMWriter::GetStoredArrayName(int i) const
{
  return STM_STORED(i, Name.c_str(), nullptr);
}

double vtkSTMWriter::GetStoredArrayBound(int i) const
{
  return STM_STORED(i, Stats.bound, std::numeric_limits<double>::quiet_NaN());
}

double vtkSTMWriter::GetStoredArrayMaxError(int i) const
{
  return STM_STORED(i, Stats.max_error, std::numeric_limits<double>::quiet_NaN());
}

double vtkSTMWriter::GetStoredArrayBytes(int i) const
{
  return STM_STORED(i, Stats.bytes, 0);
}
#undef STM_STORED

const char* vtkSTMWriter::GetStoredArraysReport() const
{
  return this->Internal->ReportText.c_str();
}

//------------------------------------------------------------------------------
void vtkSTMWriter::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "FileName: " << (this->FileName ? this->FileName : "(none)") << "\n";
  os << indent << "Codec: " << this->Codec << "\n";
  os << indent << "Mode: " << this->Mode << "\n";
  os << indent << "TargetKG: " << this->TargetKG << "\n";
  os << indent << "TargetMotion: " << this->TargetMotion << "\n";
  os << indent << "TargetSTED: " << this->TargetSTED << "\n";
  os << indent << "TargetNormal: " << this->TargetNormal << "\n";
  os << indent << "TargetNormalP95: " << this->TargetNormalP95 << "\n";
  os << indent << "Reorder: " << this->Reorder << "\n";
  os << indent << "MaxError: " << this->MaxError << "\n";
  os << indent << "MaxErrorRel: " << this->MaxErrorRel << "\n";
  os << indent << "ReferenceExtent: " << this->ReferenceExtent << "\n";
  os << indent << "Omega: " << this->Omega << "\n";
  os << indent << "QuantBits: " << this->QuantBits << "\n";
  os << indent << "BlockFrames: " << this->BlockFrames << "\n";
  os << indent << "Groups: " << this->Groups << "\n";
  os << indent << "GammaMax: " << this->GammaMax << "\n";
  os << indent << "WriteAllTimeSteps: " << this->WriteAllTimeSteps << "\n";
  os << indent << "AcceptMissedTarget: " << this->AcceptMissedTarget << "\n";
  os << indent << "DropArrays: " << this->DropArrays << "\n";
  os << indent << "DropArrayNames: " << (this->DropArrayNames ? this->DropArrayNames : "") << "\n";
  os << indent << "ArrayErrorRel: " << this->ArrayErrorRel << "\n";
  os << indent << "ArrayRmsRel: " << this->ArrayRmsRel << "\n";
  os << indent << "ArrayBounds: " << (this->ArrayBounds ? this->ArrayBounds : "") << "\n";
  os << indent << "ArrayRmsTargets: " << (this->ArrayRmsTargets ? this->ArrayRmsTargets : "")
     << "\n";
  os << indent << "ArrayRangeOfAllSteps: " << this->ArrayRangeOfAllSteps << "\n";
  os << indent << "DetectStaticArrays: " << this->DetectStaticArrays << "\n";
  os << indent << "FramesWritten: " << this->FramesWritten << "\n";
  os << indent << "LastKGPercent: " << this->LastKGPercent << "\n";
  os << indent << "LastMaxError: " << this->LastMaxError << "\n";
  os << indent << "LastMotionPercent: " << this->LastMotionPercent << "\n";
  os << indent << "LastMissedTargets: " << this->LastMissedTargets << "\n";
}
