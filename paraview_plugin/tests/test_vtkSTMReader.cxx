// Tests of the VTK module alone (no ParaView): vtkSTMReader against libstm's own
// decoder, its error reporting, and vtkSTMWriter's time loop.
#define CATCH_CONFIG_MAIN
#include <catch2/catch.hpp>

#include "vtkSTMReader.h"
#include "vtkSTMWriter.h"

#include <vtkCallbackCommand.h>
#include <vtkCell.h>
#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkCellType.h>
#include <vtkCommand.h>
#include <vtkDataArray.h>
#include <vtkDoubleArray.h>
#include <vtkFieldData.h>
#include <vtkFloatArray.h>
#include <vtkIdList.h>
#include <vtkIdTypeArray.h>
#include <vtkInformation.h>
#include <vtkInformationVector.h>
#include <vtkBitArray.h>
#include <vtkIntArray.h>
#include <vtkStringArray.h>
#include <vtkTypeInt16Array.h>
#include <vtkTypeInt64Array.h>
#include <vtkTypeInt8Array.h>
#include <vtkTypeUInt16Array.h>
#include <vtkTypeUInt32Array.h>
#include <vtkTypeUInt64Array.h>
#include <vtkTypeUInt8Array.h>
#include <vtkDataArraySelection.h>
#include <vtkCharArray.h>
#include <vtkLongLongArray.h>
#include <vtkUnsignedShortArray.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataAlgorithm.h>
#include <vtkStreamingDemandDrivenPipeline.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnsignedIntArray.h>
#include <vtkUnstructuredGrid.h>

#include <stm.h>

#include <glob.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cctype>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

namespace
{
std::string TempPath(const std::string& name)
{
  return std::string(STM_PV_TEST_TMP) + "/" + name;
}

// A waving sheet of nx*ny vertices, two triangles per quad, F frames.
struct Sheet
{
  uint32_t nx = 24, ny = 16;
  uint32_t V() const { return nx * ny; }
  std::vector<uint32_t> Triangles() const
  {
    std::vector<uint32_t> t;
    for (uint32_t j = 0; j + 1 < ny; j++)
      for (uint32_t i = 0; i + 1 < nx; i++)
      {
        uint32_t a = j * nx + i, b = a + 1, c = a + nx, d = c + 1;
        t.insert(t.end(), { a, b, d, a, d, c });
      }
    return t;
  }
  void Frame(uint32_t f, float* xyz) const
  {
    for (uint32_t j = 0; j < ny; j++)
      for (uint32_t i = 0; i < nx; i++)
      {
        float* p = xyz + 3 * (j * nx + i);
        float x = float(i) / float(nx - 1), y = float(j) / float(ny - 1);
        // Two motions in turn, so the adaptive encoder cuts segments.
        float phase = 0.15f * float(f);
        p[0] = x;
        p[1] = y + (f > 30 ? 0.1f * std::sin(3.0f * x + phase) : 0.0f);
        p[2] = 0.2f * std::sin(4.0f * x + phase) * (f > 30 ? 0.3f : 1.0f) + 0.05f * y * y;
      }
  }
};

// Encodes the sheet (frames at times 0.5 + 0.25 f) and returns the path.
std::string EncodeSheet(const std::string& name, uint32_t frames)
{
  Sheet s;
  std::vector<uint32_t> tris = s.Triangles();
  std::vector<float> xyz(3 * size_t(s.V()) * frames);
  std::vector<double> times(frames);
  for (uint32_t f = 0; f < frames; f++)
  {
    s.Frame(f, xyz.data() + 3 * size_t(s.V()) * f);
    times[f] = 0.5 + 0.25 * f;
  }
  std::string path = TempPath(name);
  stm_encoder* enc = nullptr;
  REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
  // The adaptive segmentation (several segments, several groups) with the default codec.
  REQUIRE(stm_encoder_set_param(enc, STM_PARAM_MODE, 1) == STM_OK);
  REQUIRE(stm_encoder_set_param(enc, STM_PARAM_GAMMA_MAX, 20) == STM_OK);
  REQUIRE(stm_encoder_set_triangles(enc, s.V(), tris.size() / 3, tris.data()) == STM_OK);
  REQUIRE(stm_encoder_open_file(enc, path.c_str()) == STM_OK);
  REQUIRE(stm_encoder_push_frames(enc, xyz.data(), frames, times.data()) == STM_OK);
  REQUIRE(stm_encoder_finish(enc) == STM_OK);
  stm_encoder_free(enc);
  return path;
}

std::vector<char> ReadBytes(const std::string& path)
{
  std::ifstream f(path, std::ios::binary);
  return std::vector<char>(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

void WriteBytes(const std::string& path, const char* data, size_t size)
{
  std::ofstream f(path, std::ios::binary);
  f.write(data, static_cast<std::streamsize>(size));
}

// Counts ErrorEvents and WarningEvents of one object and keeps the last message.
struct Messages
{
  int errors = 0, warnings = 0;
  std::string last;
  vtkNew<vtkCallbackCommand> cb;
  explicit Messages(vtkObject* o)
  {
    cb->SetClientData(this);
    cb->SetCallback([](vtkObject*, unsigned long event, void* self, void* data) {
      Messages* m = static_cast<Messages*>(self);
      (event == vtkCommand::ErrorEvent ? m->errors : m->warnings)++;
      m->last = data ? static_cast<const char*>(data) : "";
    });
    o->AddObserver(vtkCommand::ErrorEvent, cb);
    o->AddObserver(vtkCommand::WarningEvent, cb);
  }
};

// Update the reader to time t; returns the output.
vtkUnstructuredGrid* UpdateAt(vtkSTMReader* reader, double t)
{
  reader->UpdateTimeStep(t);
  return reader->GetOutput();
}

// The reader's output at frame f equals libstm's own decode of frame f, bit for bit,
// with the cells, the labels and the segment facts of that frame.
void CheckFrame(vtkSTMReader* reader, stm_decoder* dec, uint64_t f, double t)
{
  vtkUnstructuredGrid* out = UpdateAt(reader, t);
  const uint32_t V = stm_decoder_num_vertices(dec);
  REQUIRE(out->GetNumberOfPoints() == vtkIdType(V));
  REQUIRE(reader->GetCurrentFrame() == vtkIdType(f));
  std::vector<float> expected(3 * size_t(V));
  REQUIRE(stm_decoder_read_frame(dec, f, expected.data()) == STM_OK);
  vtkDataArray* pts = out->GetPoints()->GetData();
  REQUIRE(pts->GetDataType() == VTK_FLOAT);
  CHECK(std::memcmp(pts->GetVoidPointer(0), expected.data(), expected.size() * sizeof(float)) == 0);

  std::vector<double> times(stm_decoder_num_frames(dec));
  stm_decoder_get_times(dec, times.data());
  CHECK(out->GetInformation()->Get(vtkDataObject::DATA_TIME_STEP()) == times[f]);

  // The segment of frame f, found from segment_info's frame ranges.
  uint32_t segment = 0;
  for (uint32_t s = 0; s < stm_decoder_num_segments(dec); s++)
  {
    uint64_t first = 0;
    uint32_t n = 0;
    REQUIRE(stm_decoder_segment_info(dec, s, &first, &n, nullptr, nullptr, nullptr, nullptr) == STM_OK);
    if (f >= first && f < first + n)
      segment = s;
  }
  uint32_t segCase = 0, groups = 0;
  REQUIRE(stm_decoder_segment_info(dec, segment, nullptr, nullptr, nullptr, &segCase, nullptr, &groups) == STM_OK);
  vtkFieldData* fd = out->GetFieldData();
  REQUIRE(fd->GetArray("stm_segment"));
  CHECK(fd->GetArray("stm_segment")->GetTuple1(0) == segment);
  CHECK(fd->GetArray("stm_segment_case")->GetTuple1(0) == segCase);
  CHECK(fd->GetArray("stm_num_groups")->GetTuple1(0) == groups);
  CHECK(fd->GetArray("stm_frame")->GetTuple1(0) == double(f));

  std::vector<uint32_t> labels(V);
  REQUIRE(stm_decoder_segment_labels(dec, segment, labels.data()) == STM_OK);
  vtkUnsignedIntArray* group =
    vtkUnsignedIntArray::SafeDownCast(out->GetPointData()->GetArray("stm_group"));
  REQUIRE(group);
  REQUIRE(group->GetNumberOfTuples() == vtkIdType(V));
  CHECK(std::memcmp(group->GetPointer(0), labels.data(), V * sizeof(uint32_t)) == 0);
}

void CheckCells(vtkUnstructuredGrid* out, stm_decoder* dec)
{
  const size_t n = stm_decoder_num_cells(dec);
  std::vector<uint8_t> types(n);
  std::vector<uint32_t> offsets(n + 1), conn(stm_decoder_connectivity_size(dec));
  REQUIRE(stm_decoder_get_cells(dec, types.data(), offsets.data(), conn.data()) == STM_OK);
  REQUIRE(out->GetNumberOfCells() == vtkIdType(n));
  vtkNew<vtkIdList> ids;
  bool same = true;
  for (size_t c = 0; c < n && same; c++)
  {
    out->GetCellPoints(vtkIdType(c), ids);
    same = out->GetCellType(vtkIdType(c)) == types[c] &&
      ids->GetNumberOfIds() == vtkIdType(offsets[c + 1] - offsets[c]);
    for (vtkIdType i = 0; same && i < ids->GetNumberOfIds(); i++)
      same = ids->GetId(i) == vtkIdType(conn[offsets[c] + i]);
  }
  CHECK(same);
}

stm_decoder* OpenDecoder(const std::string& path)
{
  stm_decoder* dec = nullptr;
  REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
  REQUIRE(stm_decoder_open_file(dec, path.c_str()) == STM_OK);
  return dec;
}

// A temporal polydata source: the sheet at times 0..N-1; from step ChangeAt on (if
// >= 0) the last triangle is dropped, so the connectivity changes.
class SheetSource : public vtkPolyDataAlgorithm
{
public:
  static SheetSource* New();
  vtkTypeMacro(SheetSource, vtkPolyDataAlgorithm);
  int NumSteps = 40;
  int ChangeAt = -1;
  int FailAt = -1;
  int Executions = 0;
  bool DoublePoints = false; // vtkDoubleArray points, the sheet moved by Offset
  int ArrayFrom = -1;         // from this step on: point array "temperature", cell "id"
  double Offset[3] = { 0, 0, 0 };

protected:
  SheetSource() { this->SetNumberOfInputPorts(0); }
  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector* ov) override
  {
    std::vector<double> t(this->NumSteps);
    for (int i = 0; i < this->NumSteps; i++)
      t[i] = i;
    vtkInformation* info = ov->GetInformationObject(0);
    info->Set(vtkStreamingDemandDrivenPipeline::TIME_STEPS(), t.data(), this->NumSteps);
    double range[2] = { 0, double(this->NumSteps - 1) };
    info->Set(vtkStreamingDemandDrivenPipeline::TIME_RANGE(), range, 2);
    return 1;
  }
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector* ov) override
  {
    vtkInformation* info = ov->GetInformationObject(0);
    int step = 0;
    if (info->Has(vtkStreamingDemandDrivenPipeline::UPDATE_TIME_STEP()))
      step = int(std::lround(info->Get(vtkStreamingDemandDrivenPipeline::UPDATE_TIME_STEP())));
    this->Executions++;
    if (step == this->FailAt)
    {
      vtkErrorMacro("SheetSource fails at step " << step << " (on purpose)");
      return 0;
    }
    Sheet s;
    vtkNew<vtkFloatArray> xyz;
    xyz->SetNumberOfComponents(3);
    xyz->SetNumberOfTuples(s.V());
    s.Frame(uint32_t(step), xyz->GetPointer(0));
    vtkNew<vtkPoints> pts;
    if (this->DoublePoints)
    {
      vtkNew<vtkDoubleArray> xyz64;
      xyz64->SetNumberOfComponents(3);
      xyz64->SetNumberOfTuples(s.V());
      for (vtkIdType i = 0; i < 3 * vtkIdType(s.V()); i++)
        xyz64->SetValue(i, double(xyz->GetValue(i)) + this->Offset[i % 3]);
      pts->SetData(xyz64);
    }
    else
      pts->SetData(xyz);
    std::vector<uint32_t> tris = s.Triangles();
    size_t numTris = tris.size() / 3;
    if (this->ChangeAt >= 0 && step >= this->ChangeAt)
      numTris--;
    vtkNew<vtkCellArray> polys;
    for (size_t i = 0; i < numTris; i++)
    {
      vtkIdType ids[3] = { tris[3 * i], tris[3 * i + 1], tris[3 * i + 2] };
      polys->InsertNextCell(3, ids);
    }
    vtkPolyData* out = vtkPolyData::GetData(info);
    out->SetPoints(pts);
    out->SetPolys(polys);
    if (this->ArrayFrom >= 0 && step >= this->ArrayFrom)
    {
      vtkNew<vtkDoubleArray> temperature;
      temperature->SetName("temperature");
      temperature->SetNumberOfTuples(s.V());
      temperature->Fill(300.0 + step);
      out->GetPointData()->AddArray(temperature);
      vtkNew<vtkIntArray> id;
      id->SetName("id");
      id->SetNumberOfTuples(vtkIdType(numTris));
      id->Fill(7);
      out->GetCellData()->AddArray(id);
    }
    out->GetInformation()->Set(vtkDataObject::DATA_TIME_STEP(), double(step));
    return 1;
  }
};
vtkStandardNewMacro(SheetSource);

bool FileExists(const std::string& path)
{
  FILE* f = std::fopen(path.c_str(), "rb");
  if (f)
    std::fclose(f);
  return f != nullptr;
}

// Whether a temporary file of an encoder writing `path` exists: libstm writes
// PATH.XXXXXXXX.partial (stm.h).
bool PartialExists(const std::string& path)
{
  glob_t g;
  const bool any = glob((path + ".*.partial").c_str(), 0, nullptr, &g) == 0 && g.gl_pathc > 0;
  globfree(&g);
  return any;
}
}

TEST_CASE("reader publishes the frame times as TIME_STEPS and TIME_RANGE")
{
  std::string path = EncodeSheet("sheet_times.stm", 80);
  vtkNew<vtkSTMReader> reader;
  reader->SetFileName(path.c_str());
  REQUIRE(reader->CanReadFile(path.c_str()) == 1);
  reader->UpdateInformation();
  vtkInformation* info = reader->GetOutputInformation(0);
  REQUIRE(info->Has(vtkStreamingDemandDrivenPipeline::TIME_STEPS()));
  REQUIRE(info->Length(vtkStreamingDemandDrivenPipeline::TIME_STEPS()) == 80);
  const double* t = info->Get(vtkStreamingDemandDrivenPipeline::TIME_STEPS());
  for (int f = 0; f < 80; f++)
    CHECK(t[f] == 0.5 + 0.25 * f);
  const double* range = info->Get(vtkStreamingDemandDrivenPipeline::TIME_RANGE());
  CHECK(range[0] == 0.5);
  CHECK(range[1] == 0.5 + 0.25 * 79);
  CHECK(reader->GetNumberOfFrames() == 80);
  CHECK(reader->GetNumberOfSegments() > 1);
}

TEST_CASE("reader points equal the C decoder's frames exactly, with cells and arrays")
{
  std::string path = EncodeSheet("sheet_points.stm", 80);
  stm_decoder* dec = OpenDecoder(path);
  vtkNew<vtkSTMReader> reader;
  reader->SetFileName(path.c_str());
  // Exact times, times between frames (nearest frame), before and after the range,
  // and jumps back and forth across segments.
  CheckFrame(reader, dec, 0, 0.5);
  CheckFrame(reader, dec, 1, 0.5 + 0.25 * 1);
  CheckFrame(reader, dec, 2, 0.5 + 0.25 * 2.4);
  CheckFrame(reader, dec, 3, 0.5 + 0.25 * 2.6);
  CheckFrame(reader, dec, 79, 1000.0);
  CheckFrame(reader, dec, 0, -5.0);
  CheckFrame(reader, dec, 45, 0.5 + 0.25 * 45);
  CheckFrame(reader, dec, 44, 0.5 + 0.25 * 44);
  CheckFrame(reader, dec, 30, 0.5 + 0.25 * 30);
  CheckCells(reader->GetOutput(), dec);
  stm_decoder_free(dec);
}

TEST_CASE("reader keeps the cells between time steps")
{
  std::string path = EncodeSheet("sheet_cache.stm", 40);
  vtkNew<vtkSTMReader> reader;
  reader->SetFileName(path.c_str());
  vtkCellArray* cells0 = UpdateAt(reader, 0.5)->GetCells();
  vtkCellArray* cells1 = UpdateAt(reader, 5.0)->GetCells();
  CHECK(cells0 == cells1);
  CHECK(reader->GetCurrentFrame() == 18);
}

TEST_CASE("reader points equal the C decoder on the samba animation")
{
  // Encoded by the stm tool from ../shared/data when the test runs (CTest fixture).
  std::string path = TempPath("samba.stm");
  if (!FileExists(path))
  {
    WARN("no " << path << ": skipped");
    return;
  }
  stm_decoder* dec = OpenDecoder(path);
  vtkNew<vtkSTMReader> reader;
  reader->SetFileName(path.c_str());
  for (uint64_t f : { 0, 1, 60, 174, 100, 101 })
    CheckFrame(reader, dec, f, double(f));
  CheckCells(reader->GetOutput(), dec);
  stm_decoder_free(dec);
}

TEST_CASE("reader points are the same bit for bit with decoder threads")
{
  std::string path = TempPath("samba.stm");
  if (!FileExists(path))
  {
    WARN("no " << path << ": skipped");
    return;
  }
  stm_decoder* dec = OpenDecoder(path);
  vtkNew<vtkSTMReader> reader;
  CHECK(reader->GetDecoderThreads() == 1);
  reader->SetDecoderThreads(2);
  CHECK(reader->GetDecoderThreads() == 2);
  reader->SetFileName(path.c_str());
  for (uint64_t f : { 3, 0, 174 })
    CheckFrame(reader, dec, f, double(f));
  reader->SetDecoderThreads(3); // the open decoder takes it at once
  CheckFrame(reader, dec, 90, 90.0);
  {
    Messages m(reader);
    reader->SetDecoderThreads(0); // refused, named
    CHECK(m.errors == 1);
    CHECK(m.last.find("DecoderThreads") != std::string::npos);
    CHECK(reader->GetDecoderThreads() == 3);
  }
  stm_decoder_free(dec);
}

TEST_CASE("reader reports a missing file through vtkErrorMacro")
{
  vtkNew<vtkSTMReader> reader;
  Messages m(reader);
  reader->SetFileName(TempPath("does_not_exist.stm").c_str());
  reader->Update();
  CHECK(m.errors >= 1);
  CHECK(m.last.find("does_not_exist.stm") != std::string::npos);
  CHECK(reader->CanReadFile(TempPath("does_not_exist.stm").c_str()) == 0);
}

TEST_CASE("reader reports a corrupt file through vtkErrorMacro")
{
  std::string path = EncodeSheet("sheet_corrupt_src.stm", 60);
  std::vector<char> bytes = ReadBytes(path);
  SECTION("bad magic")
  {
    bytes[1] = 'X';
    std::string bad = TempPath("sheet_bad_magic.stm");
    WriteBytes(bad, bytes.data(), bytes.size());
    vtkNew<vtkSTMReader> reader;
    Messages m(reader);
    CHECK(reader->CanReadFile(bad.c_str()) == 0);
    reader->SetFileName(bad.c_str());
    reader->Update();
    CHECK(m.errors >= 1);
    CHECK(m.last.find("Cannot read") != std::string::npos);
  }
  SECTION("a damaged segment")
  {
    bytes[bytes.size() / 2] ^= 0x5a;
    bytes[bytes.size() / 2 + 1] ^= 0x5a;
    std::string bad = TempPath("sheet_bad_segment.stm");
    WriteBytes(bad, bytes.data(), bytes.size());
    vtkNew<vtkSTMReader> reader;
    Messages m(reader);
    reader->SetFileName(bad.c_str());
    // Opening reads no segment (the index maps frames to segments), so the damage is
    // reported when a time step inside the damaged segment is asked for.
    reader->UpdateInformation();
    vtkInformation* info = reader->GetOutputInformation(0);
    const int n = info->Length(vtkStreamingDemandDrivenPipeline::TIME_STEPS());
    REQUIRE(n > 0);
    std::vector<double> times(static_cast<size_t>(n));
    info->Get(vtkStreamingDemandDrivenPipeline::TIME_STEPS(), times.data());
    for (double t : times)
      reader->UpdateTimeStep(t);
    CHECK(m.errors >= 1);
  }
}

TEST_CASE("reader shows the complete frames of a truncated file, with a warning")
{
  std::string path = EncodeSheet("sheet_trunc_src.stm", 80);
  std::vector<char> bytes = ReadBytes(path);
  std::string cut = TempPath("sheet_truncated.stm");
  WriteBytes(cut, bytes.data(), bytes.size() * 6 / 10);
  stm_decoder* dec = OpenDecoder(cut);
  REQUIRE(stm_decoder_is_truncated(dec) == 1);
  const uint64_t frames = stm_decoder_num_frames(dec);
  REQUIRE(frames > 0);
  REQUIRE(frames < 80);

  vtkNew<vtkSTMReader> reader;
  Messages m(reader);
  reader->SetFileName(cut.c_str());
  reader->UpdateInformation();
  CHECK(m.errors == 0);
  CHECK(m.warnings == 1);
  CHECK(reader->GetIsTruncated());
  CHECK(reader->GetNumberOfFrames() == vtkIdType(frames));
  CheckFrame(reader, dec, 0, 0.5);
  CheckFrame(reader, dec, frames - 1, 1e9);
  CHECK(m.errors == 0);
  stm_decoder_free(dec);

  // Cut inside the header: nothing to show, an error.
  std::string stub = TempPath("sheet_stub.stm");
  WriteBytes(stub, bytes.data(), 20);
  vtkNew<vtkSTMReader> r2;
  Messages m2(r2);
  r2->SetFileName(stub.c_str());
  r2->Update();
  CHECK(m2.errors >= 1);
}

namespace
{
// The sheet source's 40 frames, and libstm's decode of the file at path.
void OriginalAndDecoded(const std::string& path, uint32_t frames, std::vector<float>& original,
  std::vector<float>& decoded)
{
  Sheet s;
  original.assign(3 * size_t(s.V()) * frames, 0.0f);
  decoded.assign(original.size(), 0.0f);
  for (uint32_t f = 0; f < frames; f++)
    s.Frame(f, original.data() + 3 * size_t(s.V()) * f);
  stm_decoder* dec = OpenDecoder(path);
  REQUIRE(stm_decoder_num_frames(dec) == frames);
  REQUIRE(stm_decoder_read_frames(dec, 0, frames, decoded.data()) == STM_OK);
  stm_decoder_free(dec);
}

// The codec of every segment of the file at path, or 0 if they differ.
uint32_t FileCodec(const std::string& path)
{
  stm_decoder* dec = OpenDecoder(path);
  uint32_t codec = 0;
  for (uint32_t s = 0; s < stm_decoder_num_segments(dec); s++)
  {
    uint32_t c = 0;
    REQUIRE(stm_decoder_segment_info(dec, s, nullptr, nullptr, nullptr, nullptr, &c, nullptr) == STM_OK);
    codec = (s == 0 || c == codec) ? c : 0;
  }
  stm_decoder_free(dec);
  return codec;
}

double MaxAbsDifference(const std::vector<float>& a, const std::vector<float>& b)
{
  double m = 0;
  for (size_t i = 0; i < a.size(); i++)
    m = std::max(m, std::fabs(double(a[i]) - double(b[i])));
  return m;
}

double DefaultOf(stm_param param)
{
  double v = -1;
  REQUIRE(stm_param_bounds(param, nullptr, nullptr, &v) == STM_OK);
  return v;
}
}

TEST_CASE("writer defaults are libstm's: the trajectory codec in long blocks, the visual default")
{
  vtkNew<vtkSTMWriter> writer;
  CHECK(writer->GetCodec() == DefaultOf(STM_PARAM_CODEC));
  CHECK(writer->GetCodec() == 3);
  CHECK(writer->GetMode() == DefaultOf(STM_PARAM_MODE));
  CHECK(writer->GetMode() == 2);
  CHECK(writer->GetTargetKG() == DefaultOf(STM_PARAM_TARGET_KG));
  CHECK(writer->GetTargetMotion() == DefaultOf(STM_PARAM_TARGET_MOTION));
  CHECK(writer->GetTargetSTED() == DefaultOf(STM_PARAM_TARGET_STED));
  CHECK(writer->GetTargetNormal() == DefaultOf(STM_PARAM_TARGET_NORMAL));
  CHECK(writer->GetTargetNormalP95() == DefaultOf(STM_PARAM_TARGET_NORMAL_P95));
  CHECK(writer->GetReorder() == DefaultOf(STM_PARAM_REORDER));
  CHECK(writer->GetAcceptMissedTarget() == 0);
  CHECK(writer->GetMaxError() == DefaultOf(STM_PARAM_MAX_ERROR));
  CHECK(writer->GetMaxErrorRel() == DefaultOf(STM_PARAM_MAX_ERROR_REL));
  CHECK(writer->GetOmega() == DefaultOf(STM_PARAM_OMEGA));
  CHECK(writer->GetQuantBits() == DefaultOf(STM_PARAM_QUANT_BITS));
  std::ostringstream printed;
  writer->Print(printed);
  CHECK(printed.str().find("Codec: 3") != std::string::npos);
  CHECK(printed.str().find("MaxErrorRel: 0") != std::string::npos);

  vtkNew<SheetSource> source;
  std::string out = TempPath("sheet_default.stm");
  std::remove(out.c_str());
  writer->SetInputConnection(source->GetOutputPort());
  writer->SetFileName(out.c_str());
  REQUIRE(writer->Write() == 1);
  CHECK(writer->GetFramesWritten() == 40);
  CHECK(FileCodec(out) == 3);
  stm_decoder* dec = OpenDecoder(out);
  double mode = -1, target_kg = -1;
  REQUIRE(stm_decoder_get_param(dec, STM_PARAM_MODE, &mode) == STM_OK);
  CHECK(mode == 2);
  // The visual default (stm.h): recorded as target_kg 0, its STED in the records.
  REQUIRE(stm_decoder_get_param(dec, STM_PARAM_TARGET_KG, &target_kg) == STM_OK);
  CHECK(target_kg == 0);
  stm_error_stats stats;
  REQUIRE(stm_decoder_stats(dec, &stats) == STM_OK);
  CHECK(stats.sted <= STM_VISUAL_STED * (1 + 1e-9));
  CHECK(stats.missed == 0);
  stm_decoder_free(dec);

  std::vector<float> original, decoded;
  OriginalAndDecoded(out, 40, original, decoded);
  double kg = 0;
  REQUIRE(stm_metric_kg_error(Sheet().V(), 40, original.data(), decoded.data(), &kg) == STM_OK);
  CHECK(kg > 0);
  CHECK(kg <= STM_VISUAL_KG * (1 + 1e-4));
}

TEST_CASE("writer Reorder 2 stores a smaller connectivity and the input ids")
{
  vtkNew<SheetSource> source;
  size_t conn[2] = { 0, 0 };
  for (int reorder : { 0, 2 })
  {
    INFO("Reorder " << reorder);
    vtkNew<vtkSTMWriter> writer;
    std::string out = TempPath("sheet_reorder_" + std::to_string(reorder) + ".stm");
    std::remove(out.c_str());
    writer->SetInputConnection(source->GetOutputPort());
    writer->SetFileName(out.c_str());
    writer->SetReorder(reorder);
    writer->SetMaxError(1e-3);
    REQUIRE(writer->Write() == 1);
    stm_decoder* dec = OpenDecoder(out);
    conn[reorder / 2] = stm_decoder_connectivity_bytes(dec);
    stm_decoder_free(dec);
    if (reorder == 0)
      continue;
    std::vector<float> original, decoded;
    OriginalAndDecoded(out, 40, original, decoded);
    vtkNew<vtkSTMReader> reader;
    reader->SetFileName(out.c_str());
    reader->UpdateInformation();
    vtkInformation* info = reader->GetOutputInformation(0);
    const double* times = info->Get(vtkStreamingDemandDrivenPipeline::TIME_STEPS());
    reader->UpdateTimeStep(times[5]);
    vtkUnstructuredGrid* g = reader->GetOutput();
    auto* ids = vtkUnsignedIntArray::SafeDownCast(g->GetPointData()->GetArray("stm_original_point_ids"));
    REQUIRE(ids != nullptr);
    const size_t V = size_t(g->GetNumberOfPoints());
    double worst = 0;
    for (size_t i = 0; i < V; i++)
    {
      double p[3];
      g->GetPoint(vtkIdType(i), p);
      const size_t in = ids->GetValue(vtkIdType(i));
      REQUIRE(in < V);
      for (int a = 0; a < 3; a++)
        worst = std::max(worst, std::fabs(p[a] - double(original[3 * (5 * V + in) + a])));
    }
    CHECK(worst <= 1e-3 * (1 + 1e-6));
  }
  CHECK(conn[1] < conn[0]);
}

TEST_CASE("the writer proxy's XML defaults are libstm's")
{
  // ParaView shows the XML's default_values, not the C++ object's: they must agree.
  std::vector<char> bytes = ReadBytes(STM_PV_PLUGIN_XML);
  const std::string xml(bytes.begin(), bytes.end());
  const size_t writer = xml.find("<WriterProxy name=\"STMWriter\"");
  REQUIRE(writer != std::string::npos);
  struct
  {
    const char* name;
    stm_param param;
  } props[] = { { "Codec", STM_PARAM_CODEC }, { "Mode", STM_PARAM_MODE },
    { "TargetKG", STM_PARAM_TARGET_KG }, { "TargetMotion", STM_PARAM_TARGET_MOTION },
    { "TargetSTED", STM_PARAM_TARGET_STED }, { "TargetNormal", STM_PARAM_TARGET_NORMAL },
    { "TargetNormalP95", STM_PARAM_TARGET_NORMAL_P95 }, { "Reorder", STM_PARAM_REORDER },
    { "MaxError", STM_PARAM_MAX_ERROR }, { "MaxErrorRel", STM_PARAM_MAX_ERROR_REL },
    { "ReferenceExtent", STM_PARAM_REFERENCE_EXTENT },
    { "Omega", STM_PARAM_OMEGA }, { "QuantBits", STM_PARAM_QUANT_BITS },
    { "BlockFrames", STM_PARAM_BLOCK_FRAMES }, { "Groups", STM_PARAM_GROUPS },
    { "GammaMax", STM_PARAM_GAMMA_MAX } };
  for (const auto& p : props)
  {
    INFO(p.name);
    const size_t at = xml.find("name=\"" + std::string(p.name) + "\"", writer);
    REQUIRE(at != std::string::npos);
    const size_t end = xml.find('>', at);
    const size_t def = xml.find("default_values=\"", at);
    REQUIRE(def < end);
    CHECK(std::stod(xml.substr(def + 16)) == DefaultOf(p.param));
  }
  // The Codec and Mode enumerations spell stm.h's ids: each entry's text begins with
  // the library's name of its value, and every id the library names is offered.
  struct
  {
    const char* property;
    const char* (*name)(int);
  } enums[] = { { "Codec", [](int id) { return stm_codec_name(static_cast<stm_codec>(id)); } },
    { "Mode", [](int id) { return stm_mode_name(static_cast<stm_mode>(id)); } } };
  for (const auto& e : enums)
  {
    INFO(e.property);
    const size_t at = xml.find("name=\"" + std::string(e.property) + "\"", writer);
    const size_t end = xml.find("</EnumerationDomain>", at);
    REQUIRE(end != std::string::npos);
    int entries = 0;
    for (size_t pos = xml.find("<Entry value=\"", at); pos < end;
         pos = xml.find("<Entry value=\"", pos + 1))
    {
      const int id = std::stoi(xml.substr(pos + 14));
      const size_t text = xml.find("text=\"", pos) + 6;
      const char* name = e.name(id);
      INFO("entry " << id);
      REQUIRE(name != nullptr);
      std::string label = xml.substr(text, std::strlen(name));
      for (auto& c : label)
        c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      CHECK(label == name);
      entries++;
    }
    int named = 0;
    for (int id = 0; id < 256; id++)
      named += e.name(id) != nullptr;
    CHECK(entries == named);
  }
}

TEST_CASE("writer with MaxError keeps every coordinate within the bound")
{
  vtkNew<SheetSource> source;
  vtkNew<vtkSTMWriter> writer;
  const double bound = 1e-3;
  std::string out = TempPath("sheet_max_error.stm");
  std::remove(out.c_str());
  writer->SetInputConnection(source->GetOutputPort());
  writer->SetFileName(out.c_str());
  writer->SetMaxError(bound);
  REQUIRE(writer->Write() == 1);
  CHECK(FileCodec(out) == 3);
  std::vector<float> original, decoded;
  OriginalAndDecoded(out, 40, original, decoded);
  const double err = MaxAbsDifference(original, decoded);
  INFO("max error " << err);
  CHECK(err > 0);
  CHECK(err <= bound);
  stm_decoder* dec = OpenDecoder(out);
  double value = 0;
  REQUIRE(stm_decoder_get_param(dec, STM_PARAM_MAX_ERROR, &value) == STM_OK);
  CHECK(value == bound);
  stm_decoder_free(dec);
}

TEST_CASE("writer keeps double points double far from the origin; the reader shows the record")
{
  vtkNew<SheetSource> source;
  source->DoublePoints = true;
  source->Offset[0] = 5e5;
  source->Offset[1] = 4e6;
  vtkNew<vtkSTMWriter> writer;
  const double bound = 1e-3;
  std::string out = TempPath("sheet_f64_max_error.stm");
  std::remove(out.c_str());
  writer->SetInputConnection(source->GetOutputPort());
  writer->SetFileName(out.c_str());
  writer->SetMaxError(bound);
  REQUIRE(writer->Write() == 1);
  CHECK(writer->GetLastMissedTargets() == 0);
  CHECK(writer->GetLastMaxError() <= bound);

  vtkNew<vtkSTMReader> reader;
  reader->SetFileName(out.c_str());
  reader->UpdateInformation();
  CHECK(reader->GetInputPrecision() == 64);
  Sheet s;
  std::vector<float> f32(3 * size_t(s.V()));
  double worst = 0;
  for (int f = 0; f < 40; f++)
  {
    vtkUnstructuredGrid* g = UpdateAt(reader, f);
    REQUIRE(g->GetPoints()->GetDataType() == VTK_DOUBLE);
    s.Frame(uint32_t(f), f32.data());
    for (vtkIdType i = 0; i < vtkIdType(s.V()); i++)
    {
      double p[3];
      g->GetPoint(i, p);
      for (int k = 0; k < 3; k++)
        worst = std::max(worst, std::fabs(p[k] - (double(f32[3 * i + k]) + source->Offset[k])));
    }
  }
  INFO("max error " << worst);
  CHECK(worst > 0);
  CHECK(worst <= bound);
  vtkFieldData* fd = reader->GetOutput()->GetFieldData();
  REQUIRE(fd->GetArray("STM_max_error") != nullptr);
  CHECK(fd->GetArray("STM_max_error")->GetTuple1(0) == writer->GetLastMaxError());
  CHECK(fd->GetArray("STM_max_error")->GetTuple1(0) >= worst);
  CHECK(fd->GetArray("STM_KG_percent")->GetTuple1(0) == writer->GetLastKGPercent());
  CHECK(fd->GetArray("STM_missed_targets")->GetTuple1(0) == 0);
  // STED is recorded where the mesh has edges (0.4.0 on).
  REQUIRE(fd->GetArray("STM_STED") != nullptr);
  CHECK(std::isfinite(fd->GetArray("STM_STED")->GetTuple1(0)));
  CHECK(fd->GetArray("STM_STED")->GetTuple1(0) > 0);
  CHECK(fd->GetArray("STM_input_precision")->GetTuple1(0) == 64);
  CHECK(fd->GetArray("STM_stats_recorded")->GetTuple1(0) == 1);
}

TEST_CASE("a missed target is an error, or a warning with AcceptMissedTarget")
{
  vtkNew<SheetSource> source;
  source->DoublePoints = true;
  vtkNew<vtkSTMWriter> writer;
  Messages m(writer);
  std::string out = TempPath("sheet_f64_missed.stm");
  std::remove(out.c_str());
  writer->SetInputConnection(source->GetOutputPort());
  writer->SetFileName(out.c_str());
  writer->SetTargetMotion(1e-8); // finer than the codec reaches in its retries
  SECTION("an error by default, the complete file kept")
  {
    CHECK(writer->Write() == 0);
    CHECK(m.errors == 1);
    CHECK(m.last.find("motion target") != std::string::npos);
    CHECK((writer->GetLastMissedTargets() & STM_MISSED_MOTION) != 0);
    REQUIRE(FileExists(out));
    vtkNew<vtkSTMReader> reader;
    reader->SetFileName(out.c_str());
    reader->UpdateInformation();
    vtkUnstructuredGrid* g = UpdateAt(reader, 0);
    const int missed = int(g->GetFieldData()->GetArray("STM_missed_targets")->GetTuple1(0));
    CHECK(missed == writer->GetLastMissedTargets());
    CHECK(g->GetFieldData()->GetArray("STM_motion_percent")->GetTuple1(0) ==
      writer->GetLastMotionPercent());
  }
  SECTION("a warning with AcceptMissedTarget")
  {
    writer->AcceptMissedTargetOn();
    CHECK(writer->Write() == 1);
    CHECK(m.errors == 0);
    CHECK(m.warnings == 1);
    CHECK(m.last.find("motion target") != std::string::npos);
    CHECK((writer->GetLastMissedTargets() & STM_MISSED_MOTION) != 0);
    CHECK(FileExists(out));
  }
}

TEST_CASE("writer with MaxErrorRel keeps every coordinate within that part of the diagonal")
{
  vtkNew<SheetSource> source;
  vtkNew<vtkSTMWriter> writer;
  const double rel = 1e-3;
  std::string out = TempPath("sheet_max_error_rel.stm");
  std::remove(out.c_str());
  writer->SetInputConnection(source->GetOutputPort());
  writer->SetFileName(out.c_str());
  writer->SetMaxErrorRel(rel);
  REQUIRE(writer->Write() == 1);
  std::vector<float> original, decoded;
  OriginalAndDecoded(out, 40, original, decoded);
  // The bounding box of every point of every frame: the first frame's, which the
  // writer's MaxErrorRel refers to without a ReferenceExtent, is inside it.
  double lo[3] = { 1e30, 1e30, 1e30 }, hi[3] = { -1e30, -1e30, -1e30 };
  for (size_t i = 0; i < original.size(); i++)
  {
    lo[i % 3] = std::min(lo[i % 3], double(original[i]));
    hi[i % 3] = std::max(hi[i % 3], double(original[i]));
  }
  const double diagonal = std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) +
    (hi[1] - lo[1]) * (hi[1] - lo[1]) + (hi[2] - lo[2]) * (hi[2] - lo[2]));
  const double err = MaxAbsDifference(original, decoded);
  INFO("max error " << err << ", diagonal " << diagonal);
  CHECK(err > 0);
  CHECK(err <= rel * diagonal);
}

TEST_CASE("writer with Codec 1 (the paper's float32 PCA) stays within the Omega bound")
{
  vtkNew<SheetSource> source;
  vtkNew<vtkSTMWriter> writer;
  const double omega = 0.999;
  std::string out = TempPath("sheet_written.stm");
  std::remove(out.c_str());
  writer->SetInputConnection(source->GetOutputPort());
  writer->SetFileName(out.c_str());
  writer->SetCodec(1);
  writer->SetMode(1);
  writer->SetOmega(omega);
  REQUIRE(writer->Write() == 1);
  CHECK(writer->GetFramesWritten() == 40);
  CHECK(source->Executions == 40);
  CHECK(FileCodec(out) == 1);

  stm_decoder* dec = OpenDecoder(out);
  REQUIRE(stm_decoder_num_frames(dec) == 40);
  Sheet s;
  std::vector<float> original, decoded;
  OriginalAndDecoded(out, 40, original, decoded);
  double kg = 0;
  REQUIRE(stm_metric_kg_error(s.V(), 40, original.data(), decoded.data(), &kg) == STM_OK);
  CHECK(kg <= 100.0 * std::sqrt(1.0 - omega));
  double value = 0;
  REQUIRE(stm_decoder_get_param(dec, STM_PARAM_OMEGA, &value) == STM_OK);
  CHECK(value == omega);
  REQUIRE(stm_decoder_get_param(dec, STM_PARAM_MODE, &value) == STM_OK);
  CHECK(value == 1);
  std::vector<double> times(40);
  stm_decoder_get_times(dec, times.data());
  CHECK(times[39] == 39.0);
  CHECK(stm_decoder_num_cells(dec) == s.Triangles().size() / 3);
  stm_decoder_free(dec);
}

TEST_CASE("writer passes the codec parameters to libstm")
{
  vtkNew<SheetSource> source;
  source->NumSteps = 30;
  vtkNew<vtkSTMWriter> writer;
  std::string out = TempPath("sheet_params.stm");
  writer->SetInputConnection(source->GetOutputPort());
  writer->SetFileName(out.c_str());
  SECTION("quantized PCA in fixed blocks")
  {
    writer->SetCodec(2);
    writer->SetMode(0);
    writer->SetBlockFrames(10);
    writer->SetQuantBits(12);
    REQUIRE(writer->Write() == 1);
    CHECK(FileCodec(out) == 2);
    stm_decoder* dec = OpenDecoder(out);
    double codec = -1, mode = -1, bits = -1;
    stm_decoder_get_param(dec, STM_PARAM_CODEC, &codec);
    stm_decoder_get_param(dec, STM_PARAM_MODE, &mode);
    stm_decoder_get_param(dec, STM_PARAM_QUANT_BITS, &bits);
    CHECK(codec == 2);
    CHECK(mode == 0);
    CHECK(bits == 12);
    CHECK(stm_decoder_num_segments(dec) == 3);
    stm_decoder_free(dec);
  }
  SECTION("the trajectory codec's rate control")
  {
    writer->SetMode(1);
    writer->SetTargetKG(1.5);
    writer->SetTargetSTED(0.02);
    writer->SetMaxErrorRel(0.01);
    REQUIRE(writer->Write() == 1);
    CHECK(FileCodec(out) == 3);
    stm_decoder* dec = OpenDecoder(out);
    double mode = -1, kg = -1, sted = -1, rel = -1;
    stm_decoder_get_param(dec, STM_PARAM_MODE, &mode);
    stm_decoder_get_param(dec, STM_PARAM_TARGET_KG, &kg);
    stm_decoder_get_param(dec, STM_PARAM_TARGET_STED, &sted);
    stm_decoder_get_param(dec, STM_PARAM_MAX_ERROR_REL, &rel);
    CHECK(mode == 1);
    CHECK(kg == 1.5);
    CHECK(sted == 0.02);
    CHECK(rel == 0.01);
    stm_decoder_free(dec);
  }
  SECTION("an invalid value is reported, and no file is written")
  {
    Messages m(writer);
    std::remove(out.c_str());
    writer->SetMaxErrorRel(2.0);
    CHECK(writer->Write() == 0);
    CHECK(m.errors >= 1);
    CHECK(m.last.find("max_error_rel") != std::string::npos);
    CHECK_FALSE(FileExists(out));
  }
  SECTION("Codec and Mode are clamped to their ranges")
  {
    writer->SetCodec(7);
    writer->SetMode(5);
    CHECK(writer->GetCodec() == 3);
    CHECK(writer->GetMode() == 2);
    writer->SetCodec(0);
    writer->SetMode(-1);
    CHECK(writer->GetCodec() == 1);
    CHECK(writer->GetMode() == 0);
  }
}

TEST_CASE("writer stores point and cell arrays, or drops them when told")
{
  vtkNew<SheetSource> source;
  vtkNew<vtkSTMWriter> writer;
  Messages m(writer);
  std::string out = TempPath("sheet_arrays.stm");
  std::remove(out.c_str());
  writer->SetInputConnection(source->GetOutputPort());
  writer->SetFileName(out.c_str());
  CHECK(writer->GetDropArrays() == 0);
  SECTION("stored by default, every one")
  {
    source->ArrayFrom = 0;
    REQUIRE(writer->Write() == 1);
    CHECK(m.errors == 0);
    REQUIRE(writer->GetNumberOfStoredArrays() == 2);
    CHECK(std::string(writer->GetStoredArrayName(0)) == "temperature");
    CHECK(writer->GetStoredArrayAssociation(0) == 0);
    CHECK(std::string(writer->GetStoredArrayName(1)) == "id");
    CHECK(writer->GetStoredArrayAssociation(1) == 1);
    CHECK(writer->GetStoredArrayBound(0) == 0);
    CHECK(writer->GetStoredArrayBytes(0) > 0);
    CHECK(std::string(writer->GetStoredArraysReport()).find("point array temperature (float64, 1 component): exact") != std::string::npos);
  }
  SECTION("an array that appears at a later step is refused there, naming it")
  {
    source->ArrayFrom = 5;
    CHECK(writer->Write() == 0);
    CHECK(writer->GetErrorCode() != 0);
    CHECK(m.last.find("time step 5") != std::string::npos);
    CHECK(m.last.find("point array temperature (double, 1 component), which time step 0 has not") != std::string::npos);
    CHECK(m.last.find("DropArrayNames=id,temperature") != std::string::npos);
    CHECK_FALSE(FileExists(out));
    CHECK_FALSE(PartialExists(out));
  }
  SECTION("written without them, with a warning, when DropArrays is on")
  {
    source->ArrayFrom = 0;
    writer->DropArraysOn();
    CHECK(writer->Write() == 1);
    CHECK(m.errors == 0);
    CHECK(m.warnings == 1);
    CHECK(m.last.find("without point array temperature") != std::string::npos);
    CHECK(writer->GetNumberOfStoredArrays() == 0);
    CHECK(FileExists(out));
    stm_decoder* dec = OpenDecoder(out);
    CHECK(stm_decoder_num_arrays(dec) == 0);
    stm_decoder_free(dec);
  }
}

TEST_CASE("writer stores voxels and pixels as hexahedra and quads, and names the cells it refuses")
{
  // Two voxels side by side and a pixel on top: VTK numbers their points row by row.
  vtkNew<vtkPoints> pts;
  for (int z = 0; z < 2; z++)
    for (int y = 0; y < 2; y++)
      for (int x = 0; x < 3; x++)
        pts->InsertNextPoint(x, y + 0.1 * x * x, z + 0.05 * y);
  vtkNew<vtkUnstructuredGrid> grid;
  grid->SetPoints(pts);
  auto id = [](int x, int y, int z) { return vtkIdType(x + 3 * y + 6 * z); };
  for (int x = 0; x < 2; x++)
  {
    vtkIdType v[8] = { id(x, 0, 0), id(x + 1, 0, 0), id(x, 1, 0), id(x + 1, 1, 0), id(x, 0, 1),
      id(x + 1, 0, 1), id(x, 1, 1), id(x + 1, 1, 1) };
    grid->InsertNextCell(VTK_VOXEL, 8, v);
  }
  vtkIdType p[4] = { id(0, 0, 1), id(1, 0, 1), id(0, 1, 1), id(1, 1, 1) };
  grid->InsertNextCell(VTK_PIXEL, 4, p);
  vtkNew<vtkSTMWriter> writer;
  Messages m(writer);
  std::string out = TempPath("voxels.stm");
  std::remove(out.c_str());
  writer->SetInputData(grid);
  writer->SetFileName(out.c_str());
  REQUIRE(writer->Write() == 1);
  vtkNew<vtkSTMReader> reader;
  reader->SetFileName(out.c_str());
  reader->Update();
  vtkUnstructuredGrid* back = reader->GetOutput();
  REQUIRE(back->GetNumberOfCells() == 3);
  CHECK(back->GetCellType(0) == VTK_HEXAHEDRON);
  CHECK(back->GetCellType(2) == VTK_QUAD);
  // The same cells: each voxel's points are the hexahedron's, in hexahedron order.
  const int order[8] = { 0, 1, 3, 2, 4, 5, 7, 6 };
  vtkNew<vtkIdList> ids;
  for (vtkIdType c = 0; c < 2; c++)
  {
    back->GetCellPoints(c, ids);
    vtkCell* voxel = grid->GetCell(c);
    for (int i = 0; i < 8; i++)
      CHECK(ids->GetId(i) == voxel->GetPointId(order[i]));
  }
  back->GetCellPoints(2, ids);
  CHECK((ids->GetId(0) == p[0] && ids->GetId(1) == p[1] && ids->GetId(2) == p[3] &&
    ids->GetId(3) == p[2]));
  CHECK(m.errors == 0);

  // A quadratic tetrahedron is stored (format 1.5); a Lagrange tetrahedron of the same
  // 10 points is refused by name, with what to do, and no file.
  vtkNew<vtkUnstructuredGrid> quadratic;
  vtkNew<vtkPoints> qp;
  for (int i = 0; i < 10; i++)
    qp->InsertNextPoint(i % 3, (i / 3) % 3, i / 9);
  quadratic->SetPoints(qp);
  vtkIdType q[10] = { 0, 1, 2, 3, 4, 5, 6, 7, 8, 9 };
  quadratic->InsertNextCell(VTK_QUADRATIC_TETRA, 10, q);
  std::string out2 = TempPath("quadratic.stm");
  std::remove(out2.c_str());
  writer->SetInputData(quadratic);
  writer->SetFileName(out2.c_str());
  CHECK(writer->Write() == 1);
  CHECK(FileExists(out2));
  std::remove(out2.c_str());
  vtkNew<vtkUnstructuredGrid> lagrange;
  lagrange->SetPoints(qp);
  lagrange->InsertNextCell(VTK_LAGRANGE_TETRAHEDRON, 10, q);
  writer->SetInputData(lagrange);
  CHECK(writer->Write() == 0);
  CHECK(m.last.find("vtkLagrangeTetra (VTK type 71)") != std::string::npos);
  CHECK(m.last.find("Lagrange") != std::string::npos);
  CHECK(m.last.find("Tessellate") != std::string::npos);
  CHECK_FALSE(FileExists(out2));
}

TEST_CASE("writer stops with an error when the connectivity changes")
{
  vtkNew<SheetSource> source;
  source->ChangeAt = 7;
  vtkNew<vtkSTMWriter> writer;
  Messages m(writer);
  std::string out = TempPath("sheet_changing.stm");
  std::remove(out.c_str());
  writer->SetInputConnection(source->GetOutputPort());
  writer->SetFileName(out.c_str());
  CHECK(writer->Write() == 0);
  CHECK(m.errors == 1);
  CHECK(m.last.find("connectivity changes at time step 7") != std::string::npos);
  CHECK_FALSE(FileExists(out));
  CHECK_FALSE(PartialExists(out));

  // The same writer works again once the input is fixed.
  source->ChangeAt = -1;
  source->Modified();
  CHECK(writer->Write() == 1);
  CHECK(FileExists(out));
}

TEST_CASE("writer stops, leaving no file, when its input fails at a time step")
{
  vtkNew<SheetSource> source;
  source->FailAt = 6;
  Messages sourceMessages(source);
  vtkNew<vtkSTMWriter> writer;
  std::string out = TempPath("sheet_failing.stm");
  std::remove(out.c_str());
  writer->SetInputConnection(source->GetOutputPort());
  writer->SetFileName(out.c_str());
  writer->Write();
  CHECK(sourceMessages.errors >= 1);
  CHECK(source->Executions < 20);
  CHECK_FALSE(FileExists(out));

  // Once the input works again, a new Write() starts from step 0.
  source->FailAt = -1;
  source->Modified();
  CHECK(writer->Write() == 1);
  CHECK(writer->GetFramesWritten() == 40);
  stm_decoder* dec = OpenDecoder(out);
  CHECK(stm_decoder_num_frames(dec) == 40);
  stm_decoder_free(dec);
}

// The share of every piece of `pieces` (no ghost level), checked against the serial
// output: disjoint, balanced, every cell once, the points and cells equal through the
// global ids, every point owned once.  tests/test_mpi_pieces.py does it under MPI.
static void CheckPieces(vtkSTMReader* reader, int pieces)
{
  INFO(pieces << " pieces");
  reader->UpdatePiece(0, 1, 0);
  vtkNew<vtkUnstructuredGrid> whole;
  whole->DeepCopy(reader->GetOutput());
  std::vector<int> cellSeen(size_t(whole->GetNumberOfCells()), 0);
  std::vector<int> pointOwned(size_t(whole->GetNumberOfPoints()), 0);
  vtkIdType smallest = whole->GetNumberOfCells(), largest = 0;
  for (int p = 0; p < pieces; p++)
  {
    reader->UpdatePiece(p, pieces, 0);
    vtkUnstructuredGrid* g = reader->GetOutput();
    auto* pid = vtkIdTypeArray::SafeDownCast(g->GetPointData()->GetGlobalIds());
    auto* cid = vtkIdTypeArray::SafeDownCast(g->GetCellData()->GetGlobalIds());
    auto* ghost = vtkUnsignedCharArray::SafeDownCast(g->GetPointData()->GetArray("vtkGhostType"));
    REQUIRE(pid != nullptr);
    REQUIRE(cid != nullptr);
    REQUIRE(ghost != nullptr);
    CHECK(g->GetCellData()->GetArray("vtkGhostType") == nullptr); // no ghost level asked
    smallest = std::min(smallest, g->GetNumberOfCells());
    largest = std::max(largest, g->GetNumberOfCells());
    for (vtkIdType i = 0; i < g->GetNumberOfPoints(); i++)
    {
      double a[3], b[3];
      g->GetPoint(i, a);
      whole->GetPoint(pid->GetValue(i), b);
      REQUIRE((a[0] == b[0] && a[1] == b[1] && a[2] == b[2]));
      if (ghost->GetValue(i) == 0)
        pointOwned[size_t(pid->GetValue(i))]++;
    }
    vtkNew<vtkIdList> mine, theirs;
    for (vtkIdType c = 0; c < g->GetNumberOfCells(); c++)
    {
      const vtkIdType global = cid->GetValue(c);
      cellSeen[size_t(global)]++;
      CHECK(g->GetCellType(c) == whole->GetCellType(global));
      g->GetCellPoints(c, mine);
      whole->GetCellPoints(global, theirs);
      REQUIRE(mine->GetNumberOfIds() == theirs->GetNumberOfIds());
      for (vtkIdType j = 0; j < mine->GetNumberOfIds(); j++)
        REQUIRE(pid->GetValue(mine->GetId(j)) == theirs->GetId(j));
    }
  }
  CHECK(std::all_of(cellSeen.begin(), cellSeen.end(), [](int n) { return n == 1; }));
  CHECK(std::all_of(pointOwned.begin(), pointOwned.end(), [](int n) { return n == 1; }));
  CHECK(smallest > 0);
  CHECK(largest - smallest <= 1);
}

TEST_CASE("reader shows a point cloud as one vertex cell per point")
{
  Sheet s;
  std::vector<float> xyz(3 * size_t(s.V()) * 10);
  for (uint32_t f = 0; f < 10; f++)
    s.Frame(f, xyz.data() + 3 * size_t(s.V()) * f);
  std::string path = TempPath("cloud.stm");
  stm_encoder* enc = nullptr;
  REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
  REQUIRE(stm_encoder_set_param(enc, STM_PARAM_MODE, 0) == STM_OK);
  REQUIRE(stm_encoder_set_mesh(enc, s.V(), 0, nullptr, nullptr, nullptr) == STM_OK);
  REQUIRE(stm_encoder_open_file(enc, path.c_str()) == STM_OK);
  REQUIRE(stm_encoder_push_frames(enc, xyz.data(), 10, nullptr) == STM_OK);
  REQUIRE(stm_encoder_finish(enc) == STM_OK);
  stm_encoder_free(enc);

  vtkNew<vtkSTMReader> reader;
  reader->SetFileName(path.c_str());
  vtkUnstructuredGrid* out = UpdateAt(reader, 3.0);
  REQUIRE(out->GetNumberOfCells() == vtkIdType(s.V()));
  CHECK(out->GetCellType(0) == VTK_VERTEX);
  CHECK(out->GetCellType(vtkIdType(s.V()) - 1) == VTK_VERTEX);
  stm_decoder* dec = OpenDecoder(path);
  CheckFrame(reader, dec, 3, 3.0);
  stm_decoder_free(dec);
  // Pieces of a cloud split its vertex cells.
  CheckPieces(reader, 3);
}

TEST_CASE("reader splits the cells into balanced pieces with global ids")
{
  std::string path = EncodeSheet("sheet_pieces.stm", 20);
  vtkNew<vtkSTMReader> reader;
  Messages m(reader);
  reader->SetFileName(path.c_str());
  for (int pieces : { 2, 3, 7 })
    CheckPieces(reader, pieces);
  // The serial output has no piece arrays.
  reader->UpdatePiece(0, 1, 0);
  CHECK(reader->GetOutput()->GetPointData()->GetGlobalIds() == nullptr);
  // More pieces than cells: some pieces are empty, not an error, and every cell is
  // still in one piece.
  const vtkIdType cells = reader->GetOutput()->GetNumberOfCells();
  const int pieces = int(cells) + 2;
  vtkIdType total = 0, empty = 0;
  int emptyPiece = -1;
  for (int p = 0; p < pieces; p++)
  {
    reader->UpdatePiece(p, pieces, 0);
    total += reader->GetOutput()->GetNumberOfCells();
    empty += reader->GetOutput()->GetNumberOfCells() == 0;
    if (reader->GetOutput()->GetNumberOfCells() == 0)
      emptyPiece = p;
  }
  CHECK(total == cells);
  CHECK(empty == 2);
  CHECK(m.errors == 0);
  // An empty piece decodes no frame (its empty vertex subset must not mean "every
  // vertex"): after the split (which decodes frame 0 whole, once), stepping through
  // every time step decodes no group.
  vtkNew<vtkSTMReader> fresh;
  fresh->SetFileName(path.c_str());
  REQUIRE(emptyPiece >= 0);
  fresh->UpdatePiece(emptyPiece, pieces, 0);
  CHECK(fresh->GetOutput()->GetNumberOfCells() == 0);
  CHECK(fresh->GetOutput()->GetNumberOfPoints() == 0);
  const vtkIdType afterSplit = fresh->GetDecodedGroups();
  INFO("segments " << fresh->GetNumberOfSegments());
  for (vtkIdType f = fresh->GetNumberOfFrames() - 1; f >= 0; f--)
  {
    fresh->UpdateTimeStep(fresh->GetTimes()[size_t(f)], emptyPiece, pieces, 0);
    CHECK(fresh->GetOutput()->GetNumberOfPoints() == 0);
  }
  CHECK(fresh->GetDecodedGroups() == afterSplit);
  CHECK(m.errors == 0);
}

TEST_CASE("reader pieces of samba decode only their vertex groups, points bit for bit")
{
  // samba's one segment has 16 vertex groups; a spatial quarter of the dancer needs
  // a few of them (stm_decoder_set_vertex_subset), and its points still equal the
  // serial read's at their global ids (CheckPieces), with decoder threads too.
  std::string path = TempPath("samba.stm");
  if (!FileExists(path))
  {
    WARN("no " << path << ": skipped");
    return;
  }
  for (int threads : { 1, 2 })
  {
    vtkNew<vtkSTMReader> reader;
    Messages m(reader);
    reader->SetDecoderThreads(threads);
    reader->SetFileName(path.c_str());
    CheckPieces(reader, 4);
    CHECK(reader->GetSkippedGroups() > 0);
    CHECK(reader->GetDecodedGroups() > 0);
    CHECK(m.errors == 0);
  }
}

//------------------------------------------------------------------------------
// Point and cell arrays (issue 15): the writer stores them, the reader gives them
// back with their names, types and components, selected, in pieces.
namespace
{
// The sheet with arrays of every kind of dtype, changing with the step; Extra adds
// an array a .stm file cannot hold, or makes one change between steps.
class FieldSheet : public SheetSource
{
public:
  static FieldSheet* New();
  vtkTypeMacro(FieldSheet, SheetSource);
  std::string Extra; // "", "string", "bit", "wide", "vanish", "reshape"

protected:
  int RequestData(vtkInformation* r, vtkInformationVector** iv, vtkInformationVector* ov) override
  {
    if (!this->Superclass::RequestData(r, iv, ov))
      return 0;
    vtkInformation* info = ov->GetInformationObject(0);
    vtkPolyData* out = vtkPolyData::GetData(info);
    const int step = int(std::lround(out->GetInformation()->Get(vtkDataObject::DATA_TIME_STEP())));
    const vtkIdType V = out->GetNumberOfPoints(), C = out->GetNumberOfCells();
    vtkPointData* pd = out->GetPointData();
    vtkCellData* cd = out->GetCellData();
    if (!(this->Extra == "vanish" && step >= 5))
    {
      vtkNew<vtkDoubleArray> a;
      a->SetName("temperature");
      a->SetNumberOfTuples(V);
      for (vtkIdType i = 0; i < V; i++)
        a->SetValue(i, 300 + 20 * std::sin(0.3 * double(i) + 0.1 * step) + 1e-7 * std::cos(double(i * i)));
      if (step == 7)
        a->SetValue(0, std::nan(""));
      pd->AddArray(a);
    }
    {
      const int nc = (this->Extra == "reshape" && step >= 3) ? 2 : 3;
      vtkNew<vtkFloatArray> a;
      a->SetName("velocity");
      a->SetNumberOfComponents(nc);
      a->SetNumberOfTuples(V);
      for (vtkIdType i = 0; i < V; i++)
        for (int k = 0; k < nc; k++)
          a->SetTypedComponent(i, k, float(std::cos(0.07 * double(i) * (k + 1) + 0.15 * step) * (k + 1)));
      pd->AddArray(a);
    }
    {
      vtkNew<vtkIdTypeArray> a;
      a->SetName("node_id");
      a->SetNumberOfTuples(V);
      for (vtkIdType i = 0; i < V; i++)
        a->SetValue(i, (vtkIdType(1) << 40) + i * 1000003);
      pd->AddArray(a);
    }
    {
      vtkNew<vtkCharArray> a;
      a->SetName("flag");
      a->SetNumberOfTuples(V);
      for (vtkIdType i = 0; i < V; i++)
        a->SetValue(i, static_cast<char>(int((i + step) % 7) - 3));
      pd->AddArray(a);
    }
    {
      vtkNew<vtkUnsignedShortArray> a;
      a->SetName("level");
      a->SetNumberOfComponents(2);
      a->SetNumberOfTuples(V);
      for (vtkIdType i = 0; i < V; i++)
      {
        a->SetTypedComponent(i, 0, static_cast<unsigned short>((i * 13 + step) % 65536));
        a->SetTypedComponent(i, 1, static_cast<unsigned short>(65535 - i));
      }
      pd->AddArray(a);
    }
    {
      vtkNew<vtkTypeUInt64Array> a;
      a->SetName("big");
      a->SetNumberOfTuples(V);
      for (vtkIdType i = 0; i < V; i++)
        a->SetValue(i, (vtkTypeUInt64(1) << 63) + vtkTypeUInt64(i) * vtkTypeUInt64(step + 1) * 977);
      pd->AddArray(a);
    }
    {
      vtkNew<vtkIntArray> a;
      a->SetName("material");
      a->SetNumberOfTuples(C);
      for (vtkIdType c = 0; c < C; c++)
        a->SetValue(c, int(c % 5) - 2);
      cd->AddArray(a);
    }
    {
      vtkNew<vtkDoubleArray> a;
      a->SetName("stress");
      a->SetNumberOfComponents(9);
      a->SetNumberOfTuples(C);
      for (vtkIdType c = 0; c < C; c++)
        for (int k = 0; k < 9; k++)
          a->SetTypedComponent(c, k, 1e6 * std::sin(0.1 * double(c) + k + 0.05 * step));
      cd->AddArray(a);
    }
    {
      vtkNew<vtkTypeUInt8Array> a;
      a->SetName("u8");
      a->SetNumberOfTuples(C);
      for (vtkIdType c = 0; c < C; c++)
        a->SetValue(c, static_cast<vtkTypeUInt8>((c + step) % 256));
      cd->AddArray(a);
    }
    {
      vtkNew<vtkTypeInt16Array> a;
      a->SetName("i16");
      a->SetNumberOfTuples(C);
      for (vtkIdType c = 0; c < C; c++)
        a->SetValue(c, static_cast<vtkTypeInt16>(-3 * c + step));
      cd->AddArray(a);
    }
    {
      vtkNew<vtkLongLongArray> a;
      a->SetName("i64");
      a->SetNumberOfTuples(C);
      for (vtkIdType c = 0; c < C; c++)
        a->SetValue(c, -(long long)c * 1000000000000LL - step);
      cd->AddArray(a);
    }
    {
      vtkNew<vtkTypeUInt32Array> a;
      a->SetName("u32");
      a->SetNumberOfTuples(C);
      for (vtkIdType c = 0; c < C; c++)
        a->SetValue(c, static_cast<vtkTypeUInt32>(4000000000u - c * 7 - step));
      cd->AddArray(a);
    }
    if (this->Extra == "string")
    {
      vtkNew<vtkStringArray> a;
      a->SetName("label");
      a->SetNumberOfTuples(V);
      for (vtkIdType i = 0; i < V; i++)
        a->SetValue(i, "v" + std::to_string(i));
      pd->AddArray(a);
    }
    if (this->Extra == "bit")
    {
      vtkNew<vtkBitArray> a;
      a->SetName("mask");
      a->SetNumberOfTuples(C);
      for (vtkIdType c = 0; c < C; c++)
        a->SetValue(c, int(c & 1));
      cd->AddArray(a);
    }
    if (this->Extra == "grow")
    {
      // Zero at step 0, growing with the steps: its first step's range is 0.
      vtkNew<vtkDoubleArray> a;
      a->SetName("grow");
      a->SetNumberOfTuples(V);
      for (vtkIdType i = 0; i < V; i++)
        a->SetValue(i, 0.01 * double(i) * step + 1e-9 * std::sin(double(i)) * step);
      pd->AddArray(a);
    }
    if (this->Extra == "wide")
    {
      vtkNew<vtkDoubleArray> a;
      a->SetName("wide");
      a->SetNumberOfComponents(12);
      a->SetNumberOfTuples(V);
      a->Fill(1.0);
      pd->AddArray(a);
    }
    return 1;
  }
};
vtkStandardNewMacro(FieldSheet);

// The VTK type the reader gives each array of FieldSheet.
struct Expected
{
  const char* name;
  bool cell;
  int type;
  int components;
  bool isFloat;
};
const Expected kFieldArrays[] = {
  { "temperature", false, VTK_DOUBLE, 1, true },
  { "velocity", false, VTK_FLOAT, 3, true },
  { "node_id", false, VTK_TYPE_INT64, 1, false },
  { "flag", false, VTK_TYPE_INT8, 1, false },
  { "level", false, VTK_TYPE_UINT16, 2, false },
  { "big", false, VTK_TYPE_UINT64, 1, false },
  { "material", true, VTK_TYPE_INT32, 1, false },
  { "stress", true, VTK_DOUBLE, 9, true },
  { "u8", true, VTK_TYPE_UINT8, 1, false },
  { "i16", true, VTK_TYPE_INT16, 1, false },
  { "i64", true, VTK_TYPE_INT64, 1, false },
  { "u32", true, VTK_TYPE_UINT32, 1, false },
};

vtkDataArray* ArrayOf(vtkDataSet* ds, const Expected& e)
{
  return e.cell ? ds->GetCellData()->GetArray(e.name) : ds->GetPointData()->GetArray(e.name);
}

// Range (largest minus smallest finite value over every component).
double RangeOf(vtkDataArray* a)
{
  double lo = 1e308, hi = -1e308;
  for (vtkIdType i = 0; i < a->GetNumberOfValues(); i++)
  {
    const double v = a->GetComponent(i / a->GetNumberOfComponents(), int(i % a->GetNumberOfComponents()));
    if (std::isfinite(v))
    {
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  }
  return hi - lo;
}

// `got` equals `want`: bit for bit when bound is 0, else every value within bound
// (non-finite values exactly).  Returns the number of values that differ.
long long Differences(vtkDataArray* want, vtkDataArray* got, double bound)
{
  if (!got || got->GetNumberOfTuples() != want->GetNumberOfTuples() ||
    got->GetNumberOfComponents() != want->GetNumberOfComponents() ||
    got->GetDataTypeSize() != want->GetDataTypeSize())
    return -1;
  const int nc = want->GetNumberOfComponents();
  long long bad = 0;
  if (bound == 0)
  {
    const size_t es = size_t(want->GetDataTypeSize());
    const char* a = static_cast<const char*>(want->GetVoidPointer(0));
    const char* b = static_cast<const char*>(got->GetVoidPointer(0));
    for (vtkIdType i = 0; i < want->GetNumberOfValues(); i++)
      bad += std::memcmp(a + i * es, b + i * es, es) != 0;
    return bad;
  }
  for (vtkIdType t = 0; t < want->GetNumberOfTuples(); t++)
    for (int k = 0; k < nc; k++)
    {
      const double x = want->GetComponent(t, k), y = got->GetComponent(t, k);
      if (std::isfinite(x) ? !(std::fabs(x - y) <= bound) : std::memcmp(&x, &y, sizeof x) != 0)
        bad++;
    }
  return bad;
}

std::string WriteFieldSheet(const std::string& name, double rel)
{
  vtkNew<FieldSheet> source;
  vtkNew<vtkSTMWriter> writer;
  Messages m(writer);
  std::string out = TempPath(name);
  std::remove(out.c_str());
  writer->SetInputConnection(source->GetOutputPort());
  writer->SetFileName(out.c_str());
  writer->SetArrayErrorRel(rel);
  INFO(m.last);
  REQUIRE(writer->Write() == 1);
  CHECK(m.errors == 0);
  CHECK(writer->GetNumberOfStoredArrays() == 12);
  return out;
}
}

TEST_CASE("writer and reader: point and cell arrays of every dtype round trip exactly")
{
  const std::string path = WriteFieldSheet("fields_exact.stm", 0);
  vtkNew<FieldSheet> source;
  vtkNew<vtkSTMReader> reader;
  reader->SetFileName(path.c_str());
  reader->UpdateInformation();
  REQUIRE(reader->GetNumberOfPointArrays() == 6);
  REQUIRE(reader->GetNumberOfCellArrays() == 6);
  CHECK(std::string(reader->GetPointArrayName(0)) == "temperature");
  CHECK(std::string(reader->GetCellArrayName(1)) == "stress");
  for (double t : { 0.0, 1.0, 7.0, 20.0, 39.0, 5.0 })
  {
    source->UpdateTimeStep(t);
    vtkPolyData* want = source->GetOutput();
    vtkUnstructuredGrid* got = UpdateAt(reader, t);
    for (const Expected& e : kFieldArrays)
    {
      INFO("t = " << t << ", array " << e.name);
      vtkDataArray* g = ArrayOf(got, e);
      REQUIRE(g);
      CHECK(g->GetDataType() == e.type);
      CHECK(g->GetNumberOfComponents() == e.components);
      CHECK(Differences(ArrayOf(want, e), g, 0) == 0);
    }
    // Exact arrays: bound 0 and their bytes in the field data.
    vtkDataArray* bound = got->GetFieldData()->GetArray("STM_point_temperature_bound");
    REQUIRE(bound);
    CHECK(bound->GetTuple1(0) == 0);
    vtkDataArray* bytes = got->GetFieldData()->GetArray("STM_cell_stress_bytes");
    REQUIRE(bytes);
    CHECK(bytes->GetTuple1(0) > 0);
  }
}

TEST_CASE("writer's ArrayErrorRel bounds every float value by its first step's range; integers stay exact")
{
  const double rel = 1e-3;
  const std::string path = WriteFieldSheet("fields_bounded.stm", rel);
  vtkNew<FieldSheet> source;
  source->UpdateTimeStep(0.0);
  std::vector<double> bounds;
  for (const Expected& e : kFieldArrays)
    bounds.push_back(e.isFloat ? rel * RangeOf(ArrayOf(source->GetOutput(), e)) : 0.0);
  vtkNew<vtkSTMReader> reader;
  reader->SetFileName(path.c_str());
  for (int step = 0; step < 40; step++)
  {
    source->UpdateTimeStep(step);
    vtkUnstructuredGrid* got = UpdateAt(reader, step);
    for (size_t i = 0; i < sizeof kFieldArrays / sizeof kFieldArrays[0]; i++)
    {
      const Expected& e = kFieldArrays[i];
      INFO("step " << step << ", array " << e.name << ", bound " << bounds[i]);
      CHECK(Differences(ArrayOf(source->GetOutput(), e), ArrayOf(got, e), bounds[i] * (1 + 1e-12)) == 0);
      if (step == 0)
      {
        const std::string p = std::string("STM_") + (e.cell ? "cell_" : "point_") + e.name + "_";
        vtkDataArray* b = got->GetFieldData()->GetArray((p + "bound").c_str());
        vtkDataArray* me = got->GetFieldData()->GetArray((p + "max_error").c_str());
        REQUIRE(b);
        REQUIRE(me);
        if (e.isFloat)
        {
          CHECK(b->GetTuple1(0) > 0);
          CHECK(b->GetTuple1(0) <= bounds[i] * (1 + 1e-9));
          CHECK(me->GetTuple1(0) <= b->GetTuple1(0));
        }
        else
          CHECK(b->GetTuple1(0) == 0);
      }
    }
  }
  // A bounded float array costs fewer bytes than the exact one.
  vtkNew<vtkSTMReader> exact;
  exact->SetFileName(WriteFieldSheet("fields_exact2.stm", 0).c_str());
  exact->Update();
  reader->UpdateTimeStep(0);
  CHECK(reader->GetOutput()->GetFieldData()->GetArray("STM_cell_stress_bytes")->GetTuple1(0) <
    exact->GetOutput()->GetFieldData()->GetArray("STM_cell_stress_bytes")->GetTuple1(0));
}

TEST_CASE("reader's array selection: deselected arrays are absent, selected ones present")
{
  const std::string path = WriteFieldSheet("fields_select.stm", 0);
  vtkNew<vtkSTMReader> reader;
  reader->SetFileName(path.c_str());
  reader->UpdateInformation();
  CHECK(reader->GetPointArrayStatus("velocity") == 1);
  reader->SetPointArrayStatus("velocity", 0);
  reader->SetCellArrayStatus("stress", 0);
  reader->SetCellArrayStatus("u8", 0);
  CHECK(reader->GetPointArrayStatus("velocity") == 0);
  vtkUnstructuredGrid* out = UpdateAt(reader, 3);
  CHECK_FALSE(out->GetPointData()->GetArray("velocity"));
  CHECK_FALSE(out->GetCellData()->GetArray("stress"));
  CHECK_FALSE(out->GetCellData()->GetArray("u8"));
  CHECK_FALSE(out->GetFieldData()->GetArray("STM_cell_stress_bytes"));
  CHECK(out->GetPointData()->GetArray("temperature"));
  CHECK(out->GetCellData()->GetArray("material"));
  CHECK(out->GetPointData()->GetArray("stm_group"));
  // Selecting again re-executes (the same time step) and brings it back.
  reader->GetCellDataArraySelection()->EnableArray("stress");
  out = UpdateAt(reader, 3);
  CHECK(out->GetCellData()->GetArray("stress"));
  reader->GetPointDataArraySelection()->DisableAllArrays();
  reader->GetCellDataArraySelection()->DisableAllArrays();
  out = UpdateAt(reader, 3);
  CHECK(out->GetPointData()->GetNumberOfArrays() == 1); // stm_group
  CHECK(out->GetCellData()->GetNumberOfArrays() == 0);
  // A new file keeps the statuses of the names it shares.
  reader->SetFileName(WriteFieldSheet("fields_select2.stm", 0).c_str());
  reader->UpdateInformation();
  CHECK(reader->GetNumberOfPointArrays() == 6);
  CHECK(reader->GetPointArrayStatus("temperature") == 0);
}

TEST_CASE("reader in pieces: every piece carries its points' and cells' share of every array")
{
  const std::string path = WriteFieldSheet("fields_pieces.stm", 0);
  vtkNew<vtkSTMReader> serial;
  serial->SetFileName(path.c_str());
  for (double t : { 7.0, 8.0 })
  {
    serial->UpdateTimeStep(t);
    vtkNew<vtkUnstructuredGrid> whole;
    whole->DeepCopy(serial->GetOutput());
    for (int ghosts : { 0, 1 })
    {
      const int pieces = 3;
      std::vector<int> cellsSeen(size_t(whole->GetNumberOfCells()), 0);
      for (int p = 0; p < pieces; p++)
      {
        vtkNew<vtkSTMReader> reader;
        reader->SetFileName(path.c_str());
        reader->UpdateTimeStep(t, p, pieces, ghosts);
        vtkUnstructuredGrid* out = reader->GetOutput();
        auto* pid = vtkIdTypeArray::SafeDownCast(out->GetPointData()->GetGlobalIds());
        auto* cid = vtkIdTypeArray::SafeDownCast(out->GetCellData()->GetGlobalIds());
        REQUIRE(pid);
        REQUIRE(cid);
        REQUIRE(out->GetNumberOfCells() > 0);
        for (vtkIdType c = 0; c < out->GetNumberOfCells(); c++)
          cellsSeen[size_t(cid->GetValue(c))]++;
        for (const Expected& e : kFieldArrays)
        {
          INFO("t " << t << ", piece " << p << ", ghosts " << ghosts << ", array " << e.name);
          vtkDataArray* mine = ArrayOf(out, e);
          vtkDataArray* all = ArrayOf(whole, e);
          REQUIRE(mine);
          REQUIRE(mine->GetDataType() == all->GetDataType());
          vtkIdTypeArray* ids = e.cell ? cid : pid;
          REQUIRE(mine->GetNumberOfTuples() == ids->GetNumberOfTuples());
          const size_t tuple = size_t(all->GetDataTypeSize()) * size_t(all->GetNumberOfComponents());
          long long bad = 0;
          for (vtkIdType i = 0; i < ids->GetNumberOfTuples(); i++)
            bad += std::memcmp(static_cast<char*>(mine->GetVoidPointer(0)) + size_t(i) * tuple,
                     static_cast<char*>(all->GetVoidPointer(0)) + size_t(ids->GetValue(i)) * tuple,
                     tuple) != 0;
          CHECK(bad == 0);
        }
      }
      // Every cell in some piece (with ghosts, some in two).
      CHECK(std::count(cellsSeen.begin(), cellsSeen.end(), 0) == 0);
      if (ghosts > 0)
        CHECK(std::count_if(cellsSeen.begin(), cellsSeen.end(), [](int n) { return n > 1; }) > 0);
    }
  }
}

TEST_CASE("reader gives a static array at every time step, a time-varying one per step")
{
  // Written with libstm's C API: the ParaView writer stores every array per step.
  Sheet s;
  std::vector<uint32_t> tris = s.Triangles();
  const uint32_t frames = 30, V = s.V();
  const size_t C = tris.size() / 3;
  const std::string path = TempPath("fields_static.stm");
  stm_encoder* enc = nullptr;
  REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
  REQUIRE(stm_encoder_set_triangles(enc, V, C, tris.data()) == STM_OK);
  uint32_t rest = 0, region = 0, heat = 0;
  REQUIRE(stm_encoder_add_array(enc, "rest", STM_POINT_DATA, STM_DTYPE_FLOAT64, 3, STM_ARRAY_STATIC, &rest) == STM_OK);
  REQUIRE(stm_encoder_add_array(enc, "region", STM_CELL_DATA, STM_DTYPE_INT32, 1, STM_ARRAY_STATIC, &region) == STM_OK);
  REQUIRE(stm_encoder_add_array(enc, "heat", STM_POINT_DATA, STM_DTYPE_FLOAT32, 1, 0, &heat) == STM_OK);
  REQUIRE(stm_encoder_open_file(enc, path.c_str()) == STM_OK);
  std::vector<double> restValues(3 * size_t(V));
  for (size_t i = 0; i < restValues.size(); i++)
    restValues[i] = std::sqrt(double(i) + 0.5);
  std::vector<int32_t> regionValues(C);
  for (size_t c = 0; c < C; c++)
    regionValues[c] = int32_t(c * 31 % 11) - 5;
  REQUIRE(stm_encoder_push_array(enc, rest, restValues.data(), 1) == STM_OK);
  REQUIRE(stm_encoder_push_array(enc, region, regionValues.data(), 1) == STM_OK);
  auto heatAt = [&](uint32_t f) {
    std::vector<float> h(V);
    for (uint32_t i = 0; i < V; i++)
      h[i] = float(std::exp(-0.01 * double(i)) * (1 + f));
    return h;
  };
  std::vector<float> xyz(3 * size_t(V));
  for (uint32_t f = 0; f < frames; f++)
  {
    std::vector<float> h = heatAt(f);
    REQUIRE(stm_encoder_push_array(enc, heat, h.data(), 1) == STM_OK);
    s.Frame(f, xyz.data());
    const double t = f;
    REQUIRE(stm_encoder_push_frames(enc, xyz.data(), 1, &t) == STM_OK);
  }
  REQUIRE(stm_encoder_finish(enc) == STM_OK);
  stm_encoder_free(enc);

  vtkNew<vtkSTMReader> reader;
  reader->SetFileName(path.c_str());
  vtkDataArray* firstRest = nullptr;
  for (int pieces : { 1, 2 })
    for (double t : { 0.0, 5.0, 29.0, 12.0 })
    {
      INFO("t " << t << ", pieces " << pieces);
      reader->UpdateTimeStep(t, 0, pieces, 0);
      vtkUnstructuredGrid* out = reader->GetOutput();
      auto* r = vtkDoubleArray::SafeDownCast(out->GetPointData()->GetArray("rest"));
      auto* g = vtkIntArray::SafeDownCast(out->GetCellData()->GetArray("region"));
      auto* h = vtkFloatArray::SafeDownCast(out->GetPointData()->GetArray("heat"));
      REQUIRE(r);
      REQUIRE(g);
      REQUIRE(h);
      REQUIRE(r->GetNumberOfComponents() == 3);
      auto* pid = vtkIdTypeArray::SafeDownCast(out->GetPointData()->GetGlobalIds());
      auto* cid = vtkIdTypeArray::SafeDownCast(out->GetCellData()->GetGlobalIds());
      const std::vector<float> hv = heatAt(uint32_t(t));
      long long bad = 0;
      for (vtkIdType i = 0; i < out->GetNumberOfPoints(); i++)
      {
        const vtkIdType v = pid ? pid->GetValue(i) : i;
        for (int k = 0; k < 3; k++)
          bad += r->GetTypedComponent(i, k) != restValues[3 * size_t(v) + k];
        bad += h->GetValue(i) != hv[size_t(v)];
      }
      for (vtkIdType c = 0; c < out->GetNumberOfCells(); c++)
        bad += g->GetValue(c) != regionValues[size_t(cid ? cid->GetValue(c) : c)];
      CHECK(bad == 0);
      // Serial: the static array is decoded once and shared by every time step.
      if (pieces == 1)
      {
        if (!firstRest)
          firstRest = r;
        CHECK(r == firstRest);
      }
    }
}

TEST_CASE("writer refuses arrays a .stm file cannot hold, naming them and what to do")
{
  vtkNew<FieldSheet> source;
  vtkNew<vtkSTMWriter> writer;
  Messages m(writer);
  const std::string out = TempPath("fields_refused.stm");
  std::remove(out.c_str());
  writer->SetInputConnection(source->GetOutputPort());
  writer->SetFileName(out.c_str());
  struct Case
  {
    const char* extra;
    const char* says[3];
    const char* drop;
  } cases[] = {
    { "string", { "time step 0", "point array label (string, 1 component) holds string values", "DropArrayNames=label" }, "label" },
    { "bit", { "time step 0", "cell array mask (bit, 1 component)", "DropArrayNames=mask" }, "mask" },
    { "wide", { "point array wide (double, 12 components) has 12 components", "Extract Component", "DropArrayNames=wide" }, "wide" },
    { "vanish", { "time step 5", "no point array temperature, which time step 0 has", "DropArrayNames=temperature" }, "temperature" },
    { "reshape", { "time step 3", "point array velocity (float, 2 components) where time step 0 has float32, 3 components", "DropArrayNames=velocity" }, "velocity" },
  };
  for (const Case& c : cases)
  {
    INFO("case " << c.extra << ": " << m.last);
    source->Extra = c.extra;
    source->Modified();
    m.errors = 0;
    writer->SetDropArrayNames(nullptr);
    CHECK(writer->Write() == 0);
    CHECK(writer->GetErrorCode() != 0);
    CHECK(m.errors == 1);
    for (const char* say : c.says)
      CHECK(m.last.find(say) != std::string::npos);
    CHECK_FALSE(FileExists(out));
    CHECK_FALSE(PartialExists(out));
    // Left out by name: written, with the other arrays, and a warning naming it.
    writer->SetDropArrayNames(c.drop);
    m.errors = m.warnings = 0;
    CHECK(writer->Write() == 1);
    CHECK(m.errors == 0);
    CHECK(m.warnings == 1);
    CHECK(m.last.find(std::string("array ") + c.drop) != std::string::npos);
    CHECK(writer->GetNumberOfStoredArrays() == (std::string(c.drop) == "temperature" || std::string(c.drop) == "velocity" ? 11 : 12));
    REQUIRE(FileExists(out));
    stm_decoder* dec = OpenDecoder(out);
    uint32_t idx = 0;
    CHECK(stm_decoder_find_array(dec, c.drop, STM_POINT_DATA, &idx) != STM_OK);
    CHECK(stm_decoder_find_array(dec, c.drop, STM_CELL_DATA, &idx) != STM_OK);
    CHECK(stm_decoder_num_arrays(dec) == uint32_t(writer->GetNumberOfStoredArrays()));
    stm_decoder_free(dec);
    std::remove(out.c_str());
  }
  SECTION("a DropArrayNames name that no array has fails the write")
  {
    source->Extra = "";
    source->Modified();
    writer->SetDropArrayNames("velocity, nope");
    m.errors = 0;
    CHECK(writer->Write() == 0);
    CHECK(m.last.find("DropArrayNames names nope") != std::string::npos);
    CHECK_FALSE(FileExists(out));
  }
}

TEST_CASE("writer: cell arrays of voxels and pixels keep the cells' order")
{
  vtkNew<vtkPoints> pts;
  for (int z = 0; z < 2; z++)
    for (int y = 0; y < 2; y++)
      for (int x = 0; x < 3; x++)
        pts->InsertNextPoint(x, y + 0.1 * x * x, z + 0.05 * y);
  vtkNew<vtkUnstructuredGrid> grid;
  grid->SetPoints(pts);
  auto id = [](int x, int y, int z) { return vtkIdType(x + 3 * y + 6 * z); };
  vtkIdType p[4] = { id(0, 0, 1), id(1, 0, 1), id(0, 1, 1), id(1, 1, 1) };
  grid->InsertNextCell(VTK_PIXEL, 4, p); // a pixel first, then two voxels
  for (int x = 0; x < 2; x++)
  {
    vtkIdType v[8] = { id(x, 0, 0), id(x + 1, 0, 0), id(x, 1, 0), id(x + 1, 1, 0), id(x, 0, 1),
      id(x + 1, 0, 1), id(x, 1, 1), id(x + 1, 1, 1) };
    grid->InsertNextCell(VTK_VOXEL, 8, v);
  }
  vtkNew<vtkIntArray> cellValue;
  cellValue->SetName("cell_value");
  for (int v : { 10, 20, 30 })
    cellValue->InsertNextValue(v);
  grid->GetCellData()->AddArray(cellValue);
  vtkNew<vtkFloatArray> pointValue;
  pointValue->SetName("point_value");
  for (vtkIdType i = 0; i < 12; i++)
    pointValue->InsertNextValue(float(i) * 1.5f);
  grid->GetPointData()->AddArray(pointValue);
  vtkNew<vtkSTMWriter> writer;
  const std::string out = TempPath("voxels_arrays.stm");
  writer->SetInputData(grid);
  writer->SetFileName(out.c_str());
  REQUIRE(writer->Write() == 1);
  vtkNew<vtkSTMReader> reader;
  reader->SetFileName(out.c_str());
  reader->Update();
  vtkUnstructuredGrid* back = reader->GetOutput();
  REQUIRE(back->GetNumberOfCells() == 3);
  CHECK(back->GetCellType(0) == VTK_QUAD);
  CHECK(back->GetCellType(1) == VTK_HEXAHEDRON);
  vtkDataArray* cv = back->GetCellData()->GetArray("cell_value");
  REQUIRE(cv);
  CHECK(Differences(cellValue, cv, 0) == 0);
  CHECK(Differences(pointValue, back->GetPointData()->GetArray("point_value"), 0) == 0);
}

TEST_CASE("writer's ArrayBounds override ArrayErrorRel per array; ArrayRangeOfAllSteps takes the series' range")
{
  vtkNew<FieldSheet> source;
  vtkNew<vtkSTMWriter> writer;
  Messages m(writer);
  const std::string out = TempPath("fields_bounds.stm");
  std::remove(out.c_str());
  writer->SetInputConnection(source->GetOutputPort());
  writer->SetFileName(out.c_str());
  SECTION("per-array bounds")
  {
    writer->SetArrayErrorRel(1e-3);
    writer->SetArrayBounds("temperature=1e-2, stress=0");
    INFO(m.last);
    REQUIRE(writer->Write() == 1);
    source->UpdateTimeStep(0);
    const double tRange = RangeOf(source->GetOutput()->GetPointData()->GetArray("temperature"));
    const double vRange = RangeOf(source->GetOutput()->GetPointData()->GetArray("velocity"));
    vtkNew<vtkSTMReader> reader;
    reader->SetFileName(out.c_str());
    vtkUnstructuredGrid* got = UpdateAt(reader, 4);
    vtkFieldData* fd = got->GetFieldData();
    CHECK(fd->GetArray("STM_point_temperature_bound")->GetTuple1(0) ==
      Approx(1e-2 * tRange).epsilon(1e-9));
    CHECK(fd->GetArray("STM_point_velocity_bound")->GetTuple1(0) == Approx(1e-3 * vRange).epsilon(1e-9));
    CHECK(fd->GetArray("STM_cell_stress_bound")->GetTuple1(0) == 0);
    source->UpdateTimeStep(4);
    vtkDataSet* want = source->GetOutput();
    CHECK(Differences(want->GetCellData()->GetArray("stress"), got->GetCellData()->GetArray("stress"), 0) == 0);
    CHECK(Differences(want->GetPointData()->GetArray("temperature"),
            got->GetPointData()->GetArray("temperature"), 1e-2 * tRange * (1 + 1e-12)) == 0);
    CHECK(Differences(want->GetPointData()->GetArray("temperature"),
            got->GetPointData()->GetArray("temperature"), 1e-3 * tRange) > 0); // the looser bound is used
  }
  SECTION("ArrayBounds naming an integer array, an array not stored, or a bad value fails")
  {
    for (const char* bad : { "material=1e-3", "nope=1e-3", "temperature=2", "temperature" })
    {
      writer->SetArrayBounds(bad);
      m.errors = 0;
      CHECK(writer->Write() == 0);
      CHECK(m.errors == 1);
      CHECK(m.last.find("ArrayBounds") != std::string::npos);
      CHECK_FALSE(FileExists(out));
    }
  }
  SECTION("a float array that is zero at step 0: exact by default, bounded by the series' range with ArrayRangeOfAllSteps")
  {
    source->Extra = "grow";
    writer->SetArrayErrorRel(1e-3);
    REQUIRE(writer->Write() == 1);
    vtkNew<vtkSTMReader> reader;
    reader->SetFileName(out.c_str());
    CHECK(UpdateAt(reader, 0)->GetFieldData()->GetArray("STM_point_grow_bound")->GetTuple1(0) == 0);
    const double exactBytes = reader->GetOutput()->GetFieldData()->GetArray("STM_point_grow_bytes")->GetTuple1(0);

    writer->ArrayRangeOfAllStepsOn();
    const int before = source->Executions;
    REQUIRE(writer->Write() == 1);
    CHECK(source->Executions - before == 2 * source->NumSteps); // read twice
    double lo = 1e308, hi = -1e308;
    for (int step = 0; step < source->NumSteps; step++)
    {
      source->UpdateTimeStep(step);
      double r[2];
      source->GetOutput()->GetPointData()->GetArray("grow")->GetRange(r, 0);
      lo = std::min(lo, r[0]);
      hi = std::max(hi, r[1]);
    }
    const double bound = 1e-3 * (hi - lo);
    vtkNew<vtkSTMReader> again;
    again->SetFileName(out.c_str());
    CHECK(UpdateAt(again, 0)->GetFieldData()->GetArray("STM_point_grow_bound")->GetTuple1(0) ==
      Approx(bound).epsilon(1e-9));
    CHECK(again->GetOutput()->GetFieldData()->GetArray("STM_point_grow_bytes")->GetTuple1(0) < exactBytes);
    long long bad = 0;
    for (int step = 0; step < source->NumSteps; step++)
    {
      source->UpdateTimeStep(step);
      bad += Differences(source->GetOutput()->GetPointData()->GetArray("grow"),
        UpdateAt(again, step)->GetPointData()->GetArray("grow"), bound * (1 + 1e-12));
    }
    CHECK(bad == 0);
  }
}

TEST_CASE("writer's DetectStaticArrays stores arrays that never change once")
{
  vtkNew<FieldSheet> source;
  vtkNew<vtkSTMWriter> writer;
  Messages m(writer);
  const std::string out = TempPath("fields_static_detect.stm");
  std::remove(out.c_str());
  writer->SetInputConnection(source->GetOutputPort());
  writer->SetFileName(out.c_str());
  writer->DetectStaticArraysOn();
  const int before = source->Executions;
  INFO(m.last);
  REQUIRE(writer->Write() == 1);
  CHECK(source->Executions - before == 2 * source->NumSteps);
  CHECK(std::string(writer->GetStoredArraysReport()).find("point array node_id (int64, 1 component, static)") != std::string::npos);
  stm_decoder* dec = OpenDecoder(out);
  REQUIRE(stm_decoder_num_arrays(dec) == 12);
  for (uint32_t i = 0; i < 12; i++)
  {
    stm_array_info info;
    REQUIRE(stm_decoder_array_info(dec, i, &info) == STM_OK);
    const std::string name = info.name;
    INFO("array " << name);
    CHECK(((info.flags & STM_ARRAY_STATIC) != 0) == (name == "node_id" || name == "material"));
  }
  stm_decoder_free(dec);
  vtkNew<vtkSTMReader> reader;
  reader->SetFileName(out.c_str());
  vtkDataArray* firstNode = nullptr;
  for (double t : { 0.0, 9.0, 39.0, 3.0 })
  {
    source->UpdateTimeStep(t);
    vtkUnstructuredGrid* got = UpdateAt(reader, t);
    for (const Expected& e : kFieldArrays)
    {
      INFO("t = " << t << ", array " << e.name);
      CHECK(Differences(ArrayOf(source->GetOutput(), e), ArrayOf(got, e), 0) == 0);
    }
    vtkDataArray* node = got->GetPointData()->GetArray("node_id");
    if (!firstNode)
      firstNode = node;
    CHECK(node == firstNode); // decoded once, shared by every time step
  }
}

TEST_CASE("writer's ArrayRmsRel: every float array's RMS error within it over the file, ArrayBounds NAME=0 stays exact")
{
  vtkNew<FieldSheet> source;
  vtkNew<vtkSTMWriter> writer;
  Messages m(writer);
  const std::string out = TempPath("fields_rms.stm");
  std::remove(out.c_str());
  writer->SetInputConnection(source->GetOutputPort());
  writer->SetFileName(out.c_str());
  writer->SetArrayRmsRel(1e-3);
  writer->SetArrayBounds("stress=0");
  INFO(m.last);
  REQUIRE(writer->Write() == 1);
  CHECK(m.errors == 0);
  source->UpdateTimeStep(0);
  const double tRange = RangeOf(source->GetOutput()->GetPointData()->GetArray("temperature"));
  const double vRange = RangeOf(source->GetOutput()->GetPointData()->GetArray("velocity"));
  vtkNew<vtkSTMReader> reader;
  reader->SetFileName(out.c_str());
  // The RMS error over every step and value, measured here (the file's segments each
  // meet the target, so the whole file does).
  double sse[2] = { 0, 0 }, n[2] = { 0, 0 };
  long long stressDiffers = 0;
  for (int step = 0; step < source->NumSteps; step++)
  {
    source->UpdateTimeStep(step);
    vtkDataSet* want = source->GetOutput();
    vtkUnstructuredGrid* got = UpdateAt(reader, step);
    const char* names[2] = { "temperature", "velocity" };
    for (int k = 0; k < 2; k++)
    {
      vtkDataArray* w = want->GetPointData()->GetArray(names[k]);
      vtkDataArray* g = got->GetPointData()->GetArray(names[k]);
      REQUIRE(g);
      for (vtkIdType i = 0; i < w->GetNumberOfValues(); i++)
      {
        const int c = w->GetNumberOfComponents();
        const double x = w->GetComponent(i / c, int(i % c)), y = g->GetComponent(i / c, int(i % c));
        if (std::isfinite(x))
        {
          sse[k] += (y - x) * (y - x);
        }
        else
        {
          CHECK(std::memcmp(&x, &y, sizeof x) == 0);
        }
        n[k] += 1;
      }
    }
    stressDiffers += Differences(want->GetCellData()->GetArray("stress"), got->GetCellData()->GetArray("stress"), 0);
  }
  const double rmsT = std::sqrt(sse[0] / n[0]), rmsV = std::sqrt(sse[1] / n[1]);
  INFO("temperature RMS " << rmsT << " of range " << tRange << ", velocity RMS " << rmsV << " of " << vRange);
  CHECK(rmsT <= 1e-3 * tRange);
  CHECK(rmsV <= 1e-3 * vRange);
  CHECK(rmsT >= 0.5e-3 * tRange); // the coarsest grid that meets it, not exact storage
  CHECK(stressDiffers == 0);
  vtkFieldData* fd = reader->GetOutput()->GetFieldData();
  CHECK(fd->GetArray("STM_point_temperature_bound")->GetTuple1(0) > 0);
  CHECK(fd->GetArray("STM_cell_stress_bound")->GetTuple1(0) == 0);
}

TEST_CASE("writer's ArrayRmsTargets override ArrayRmsRel per array; a bad entry fails")
{
  vtkNew<FieldSheet> source;
  vtkNew<vtkSTMWriter> writer;
  Messages m(writer);
  const std::string out = TempPath("fields_rms_own.stm");
  writer->SetInputConnection(source->GetOutputPort());
  writer->SetFileName(out.c_str());
  SECTION("one array's own target, the others' none")
  {
    std::remove(out.c_str());
    writer->SetArrayRmsTargets("temperature=1e-2");
    INFO(m.last);
    REQUIRE(writer->Write() == 1);
    source->UpdateTimeStep(0);
    const double tRange = RangeOf(source->GetOutput()->GetPointData()->GetArray("temperature"));
    vtkNew<vtkSTMReader> reader;
    reader->SetFileName(out.c_str());
    double sse = 0, n = 0;
    long long others = 0;
    for (int step = 0; step < source->NumSteps; step++)
    {
      source->UpdateTimeStep(step);
      vtkDataSet* want = source->GetOutput();
      vtkUnstructuredGrid* got = UpdateAt(reader, step);
      vtkDataArray* w = want->GetPointData()->GetArray("temperature");
      vtkDataArray* g = got->GetPointData()->GetArray("temperature");
      REQUIRE(g);
      for (vtkIdType i = 0; i < w->GetNumberOfTuples(); i++)
        if (std::isfinite(w->GetTuple1(i)))
        {
          sse += (g->GetTuple1(i) - w->GetTuple1(i)) * (g->GetTuple1(i) - w->GetTuple1(i));
          n += 1;
        }
      others += Differences(want->GetPointData()->GetArray("velocity"), got->GetPointData()->GetArray("velocity"), 0);
      others += Differences(want->GetCellData()->GetArray("stress"), got->GetCellData()->GetArray("stress"), 0);
    }
    const double rms = std::sqrt(sse / n);
    INFO("temperature RMS " << rms << " of range " << tRange);
    CHECK(rms <= 1e-2 * tRange);
    CHECK(rms >= 0.5e-2 * tRange); // its own target, not ArrayRmsRel's (none) nor exact
    CHECK(others == 0);            // no target: exact
  }
  SECTION("naming an integer array, an array not stored, or a bad value fails")
  {
    for (const char* bad : { "node_id=1e-3", "nosuch=1e-3", "temperature=2", "temperature" })
    {
      writer->SetArrayRmsTargets(bad);
      INFO(bad);
      CHECK(writer->Write() == 0);
      CHECK(m.last.find("ArrayRmsTargets") != std::string::npos);
    }
  }
}
