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
#include "vtkCompositeDataSet.h"
#include "vtkDataArray.h"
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

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

vtkStandardNewMacro(vtkSTMWriter);

namespace
{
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
  // Quadratic, bi- and tri-quadratic, Lagrange and Bezier cells.
  return "apply Tessellate (or Extract Surface, then Triangulate) first: libstm stores "
         "linear cells";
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
  stm_encoder* Encoder = nullptr;
  std::vector<double> Times; // the input's TIME_STEPS; empty = one frame
  size_t Step = 0;           // the time step being written
  bool InWrite = false;      // inside Write()'s loop over the time steps
  vtkIdType NumPoints = 0;
  CellLayout Cells;
  std::vector<float> Frame;     // float points not in VTK's standard layout
  std::vector<double> Frame64; // double points not in the standard layout, other types
  std::string PieceArrays;     // under MPI: the arrays of the pieces (ArraysNotStored)

  void Reset()
  {
    stm_encoder_free(this->Encoder); // removes the temporary file when unfinished
    this->Encoder = nullptr;
    this->Step = 0;
    this->NumPoints = 0;
    this->Cells = CellLayout();
  }
};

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

// The point and cell data arrays of `input` a .stm file would not hold, as
// "point array velocity (double, 3 components), ..." (empty when there are none).
// The reader's own stm_group and the ghost markers are not data of the user's.
static std::string ArraysNotStored(vtkPointSet* input)
{
  std::string out;
  struct
  {
    vtkFieldData* fd;
    const char* what;
  } sets[] = { { input->GetPointData(), "point" }, { input->GetCellData(), "cell" } };
  for (const auto& set : sets)
  {
    for (int i = 0; set.fd && i < set.fd->GetNumberOfArrays(); i++)
    {
      vtkAbstractArray* a = set.fd->GetAbstractArray(i);
      const char* name = a ? a->GetName() : nullptr;
      const std::string n = name ? name : "(unnamed)";
      if (n == "stm_group" || n == vtkDataSetAttributes::GhostArrayName() ||
        a == static_cast<vtkAbstractArray*>(set.fd == input->GetPointData()
            ? input->GetPointData()->GetGlobalIds()
            : input->GetCellData()->GetGlobalIds()))
        continue; // the reader's labels, ghost markers, global ids: structure, not data
      out += std::string(out.empty() ? "" : ", ") + set.what + " array " + n + " (" +
        a->GetDataTypeAsString() + ", " + std::to_string(a->GetNumberOfComponents()) +
        (a->GetNumberOfComponents() == 1 ? " component)" : " components)");
    }
  }
  return out;
}

//------------------------------------------------------------------------------
//------------------------------------------------------------------------------
// The pieces of every rank (Gather to rank 0) as one grid.  With global point ids on
// every non-empty piece (vtkSTMReader's, or D3's), points go back to those ids and
// each cell is kept once (ghost cells, vtkGhostType DUPLICATECELL, are left out;
// global cell ids, when every piece has them, give the cells' order), so that a file
// read in pieces is written as it was read.  Without them the pieces are appended in
// rank order, and points on the boundaries between pieces are duplicated
// (*duplicated is set).  nullptr, with `why`, when the pieces cannot be merged.
static vtkSmartPointer<vtkUnstructuredGrid> MergePieces(
  const std::vector<vtkSmartPointer<vtkDataObject>>& all, std::string& why, bool* duplicated)
{
  std::vector<vtkPointSet*> sets;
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
    vtkErrorMacro("vtkSTMWriter writes in Write(), not in Update().");
    in.Reset();
    this->SetErrorCode(vtkErrorCode::UserError);
    return 0;
  }
  vtkInformation* inInfo = inputVector[0]->GetInformationObject(0);
  vtkPointSet* input = vtkPointSet::GetData(inInfo);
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
      vtkErrorMacro("Cannot write " << (this->FileName ? this->FileName : "") << ": time step "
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
      in.PieceArrays.clear();
      for (const auto& piece : all)
        if (in.PieceArrays.empty() && vtkPointSet::SafeDownCast(piece))
          in.PieceArrays = ArraysNotStored(vtkPointSet::SafeDownCast(piece));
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
    vtkErrorMacro("The input is not a vtkPointSet (unstructured grid or polydata).");
    return fail();
  }
  if (!this->FileName || !*this->FileName)
  {
    vtkErrorMacro("No file name set.");
    return fail();
  }
  const size_t numSteps = in.Times.empty() ? 1 : in.Times.size();
  double time = 0;
  if (!in.Times.empty())
    time = in.Times[in.Step];
  else if (input->GetInformation()->Has(vtkDataObject::DATA_TIME_STEP()))
    time = input->GetInformation()->Get(vtkDataObject::DATA_TIME_STEP());

  const vtkIdType numPoints = input->GetNumberOfPoints();
  // Every step: an array may appear in some steps only.
  std::string dropped = ArraysNotStored(input);
  if (dropped.empty())
    dropped = in.PieceArrays; // under MPI, the merged grid has none of the pieces' arrays
  if (!dropped.empty() && !this->DropArrays)
  {
    vtkErrorMacro("Cannot write " << this->FileName << ": time step " << in.Step << " (t = "
                                  << time << ") has " << dropped
                                  << ", and a .stm file of this version stores positions, "
                                     "cells and times only.  Set DropArrays to write it "
                                     "without them.");
    return fail();
  }
  if (!dropped.empty() && in.Step == 0)
    vtkWarningMacro("Writing " << this->FileName << " without " << dropped
                               << " (DropArrays is on).");
  if (in.Step == 0)
  {
    if (numPoints == 0)
    {
      vtkErrorMacro("The input has no points.");
      return fail();
    }
    std::string why;
    if (!GatherCells(input, in.Cells, why))
    {
      vtkErrorMacro("Cannot write " << this->FileName << ": " << why << ".");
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
      { STM_PARAM_MAX_ERROR, this->MaxError }, { STM_PARAM_MAX_ERROR_REL, this->MaxErrorRel },
      { STM_PARAM_REFERENCE_EXTENT, this->ReferenceExtent },
      { STM_PARAM_OMEGA, this->Omega }, { STM_PARAM_QUANT_BITS, double(this->QuantBits) },
      { STM_PARAM_BLOCK_FRAMES, double(this->BlockFrames) },
      { STM_PARAM_GROUPS, double(this->Groups) }, { STM_PARAM_GAMMA_MAX, double(this->GammaMax) } };
    for (size_t i = 0; st == STM_OK && i < sizeof params / sizeof params[0]; i++)
    {
      st = stm_encoder_set_param(in.Encoder, params[i].param, params[i].value);
      if (st != STM_OK)
      {
        vtkErrorMacro("Invalid " << stm_param_name(params[i].param) << " = " << params[i].value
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
    if (st == STM_OK)
      st = stm_encoder_open_file(in.Encoder, this->FileName);
    if (st != STM_OK)
    {
      vtkErrorMacro("Cannot write " << this->FileName << ": " << stm_status_string(st) << " ("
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
      vtkErrorMacro("Cannot write " << this->FileName << ": the connectivity changes at time step "
                                    << in.Step << " (t = " << time << "): " << why
                                    << ".  A .stm file needs the same points and cells in "
                                       "every time step.");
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
    vtkErrorMacro("Cannot write time step " << in.Step << " to " << this->FileName << ": "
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
  Internals& in = *this->Internal;
  if (this->GetNumberOfInputConnections(0) < 1)
  {
    vtkErrorMacro("No input.");
    return 0;
  }
  in.Reset();
  this->FramesWritten = 0;
  this->LastKGPercent = this->LastMaxError = this->LastMotionPercent =
    std::numeric_limits<double>::quiet_NaN();
  this->LastMissedTargets = 0;
  this->SetErrorCode(vtkErrorCode::NoError);
  this->Modified();
  this->UpdateInformation(); // RequestInformation: the input's time steps
  const size_t numSteps = in.Times.empty() ? 1 : in.Times.size();
  in.InWrite = true;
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
      vtkErrorMacro("Cannot write " << (this->FileName ? this->FileName : "")
                                    << ": the input failed to produce time step " << step
                                    << (in.Times.empty() ? "" : " (t = ")
                                    << (in.Times.empty() ? 0.0 : in.Times[step])
                                    << (in.Times.empty() ? "" : ")") << ".");
      in.Reset();
      this->SetErrorCode(vtkErrorCode::UserError);
      break;
    }
  }
  in.InWrite = false;
  if (this->GetErrorCode() != vtkErrorCode::NoError)
    return 0;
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
  }
  if (st == STM_WARNING_TARGET_MISSED)
  {
    // The file is complete and valid, but it does not keep a promise its parameters
    // make: never a silent success.  The file stays, so that it can be inspected
    // (vtkSTMReader shows the same figures as field data).
    this->FramesWritten = static_cast<vtkIdType>(numSteps);
    if (this->AcceptMissedTarget)
    {
      vtkWarningMacro("Wrote " << this->FileName << " (complete and readable; accepted, "
                               "AcceptMissedTarget is on), but it does not keep its promise: "
                               << stm_encoder_error_detail(in.Encoder));
      in.Reset();
      return 1;
    }
    vtkErrorMacro("Wrote " << this->FileName << " (complete and readable), but it does "
                           "not keep its promise: " << stm_encoder_error_detail(in.Encoder)
                           << ".  Loosen the target, or set AcceptMissedTarget to accept "
                              "such a file.");
    in.Reset();
    this->SetErrorCode(vtkErrorCode::UserError);
    return 0;
  }
  if (st != STM_OK)
  {
    vtkErrorMacro("Cannot finish " << this->FileName << ": " << stm_status_string(st) << " ("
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
void vtkSTMWriter::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "FileName: " << (this->FileName ? this->FileName : "(none)") << "\n";
  os << indent << "Codec: " << this->Codec << "\n";
  os << indent << "Mode: " << this->Mode << "\n";
  os << indent << "TargetKG: " << this->TargetKG << "\n";
  os << indent << "TargetMotion: " << this->TargetMotion << "\n";
  os << indent << "TargetSTED: " << this->TargetSTED << "\n";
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
  os << indent << "FramesWritten: " << this->FramesWritten << "\n";
  os << indent << "LastKGPercent: " << this->LastKGPercent << "\n";
  os << indent << "LastMaxError: " << this->LastMaxError << "\n";
  os << indent << "LastMotionPercent: " << this->LastMotionPercent << "\n";
  os << indent << "LastMissedTargets: " << this->LastMissedTargets << "\n";
}
