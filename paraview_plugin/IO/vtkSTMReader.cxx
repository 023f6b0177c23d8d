// vtkSTMReader: a temporal vtkUnstructuredGrid from a libstm (.stm) file.
// Follows the habits of VTK's vtkNetCDFUGRIDReader (TIME_STEPS in RequestInformation,
// UPDATE_TIME_STEP honoured in RequestData) and caches what does not change with time
// as vtkOpenFOAMReader's CacheMesh does.
#include "vtkSTMReader.h"

#include "vtkAlgorithm.h"
#include "vtkCellArray.h"
#include "vtkCellType.h"
#include "vtkDoubleArray.h"
#include "vtkFieldData.h"
#include "vtkFloatArray.h"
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
#include "vtkUnsignedCharArray.h"
#include "vtkUnsignedIntArray.h"
#include "vtkUnstructuredGrid.h"

#include <stm.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <vector>

vtkStandardNewMacro(vtkSTMReader);

struct vtkSTMReader::Internals
{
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

  void Close()
  {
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
  }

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
  : Internal(new Internals)
{
  this->SetNumberOfInputPorts(0);
}

//------------------------------------------------------------------------------
vtkSTMReader::~vtkSTMReader()
{
  this->Internal->Close();
  delete this->Internal;
  delete[] this->FileName;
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
int vtkSTMReader::CanReadFile(const char* name)
{
  if (!name)
    return 0;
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
  return static_cast<vtkIdType>(this->Internal->NumVertices);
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
int vtkSTMReader::RequestInformation(
  vtkInformation*, vtkInformationVector**, vtkInformationVector* outputVector)
{
  Internals& in = *this->Internal;
  if (!in.Decoder)
  {
    if (!this->FileName || !*this->FileName)
    {
      vtkErrorMacro("No file name set.");
      return 0;
    }
    stm_decoder* dec = nullptr;
    stm_status st = stm_decoder_create(&dec, nullptr);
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

int vtkSTMReader::RequestData(
  vtkInformation*, vtkInformationVector**, vtkInformationVector* outputVector)
{
  Internals& in = *this->Internal;
  vtkInformation* outInfo = outputVector->GetInformationObject(0);
  vtkUnstructuredGrid* output = vtkUnstructuredGrid::GetData(outInfo);
  if (!in.Decoder || in.Times.empty())
  {
    vtkErrorMacro("No .stm file is open.");
    return 0;
  }

  vtkIdType frame = 0;
  if (outInfo->Has(vtkStreamingDemandDrivenPipeline::UPDATE_TIME_STEP()))
    frame = in.NearestFrame(outInfo->Get(vtkStreamingDemandDrivenPipeline::UPDATE_TIME_STEP()));

  // The file is not split: in a parallel run piece 0 holds everything, the other
  // pieces are empty (rather than each rank showing a copy).
  if (outInfo->Has(vtkStreamingDemandDrivenPipeline::UPDATE_PIECE_NUMBER()) &&
    outInfo->Get(vtkStreamingDemandDrivenPipeline::UPDATE_PIECE_NUMBER()) > 0)
  {
    output->Initialize();
    output->GetInformation()->Set(vtkDataObject::DATA_TIME_STEP(), in.Times[frame]);
    return 1;
  }

  // One frame, decoded straight into the points' storage: double when the file
  // records float64 input (each segment's origin added in double), float otherwise.
  // A new array each time: outputs handed downstream earlier must not change under
  // their consumers.
  vtkSmartPointer<vtkDataArray> xyz;
  stm_status st;
  if (in.Precision == 64)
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
  output->SetCells(in.CellTypes, in.Cells);
  output->GetPointData()->AddArray(in.Labels);
  output->GetPointData()->SetActiveScalars("stm_group");
  vtkFieldData* fd = output->GetFieldData();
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
void vtkSTMReader::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "FileName: " << (this->FileName ? this->FileName : "(none)") << "\n";
  os << indent << "Frames: " << this->GetNumberOfFrames() << "\n";
  os << indent << "Vertices: " << this->GetNumberOfVertices() << "\n";
  os << indent << "Segments: " << this->GetNumberOfSegments() << "\n";
  os << indent << "Truncated: " << this->GetIsTruncated() << "\n";
  os << indent << "InputPrecision: " << this->GetInputPrecision() << "\n";
  os << indent << "CurrentFrame: " << this->CurrentFrame << "\n";
}
