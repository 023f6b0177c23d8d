// bench_paraview_reader: time for vtkSTMReader (the ParaView plugin's VTK reader, no
// ParaView around it) to update to a new time step (issue #5, item 6).  Not a test.
//
//   bench_paraview_reader FILE.stm [REPEATS] [DECODER_THREADS]
//
// Prints one JSON object: the open time (RequestInformation: header, cells, segment
// table), the "cold" update (a frame of a segment other than the one last decoded:
// inflate the segment, then reconstruct the frame; with one segment, the first update
// of a freshly opened reader) and the "warm" update (another
// frame of the segment just decoded: reconstruction only), as medians over every
// segment times REPEATS, with min and max.  Each update is reader->UpdateTimeStep(t),
// the whole VTK pipeline pass.
#include "vtkSTMReader.h"

#include <vtkDataArray.h>
#include <vtkFieldData.h>
#include <vtkInformation.h>
#include <vtkNew.h>
#include <vtkStreamingDemandDrivenPipeline.h>
#include <vtkUnstructuredGrid.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

namespace
{
double Now()
{
  return std::chrono::duration<double, std::milli>(
    std::chrono::steady_clock::now().time_since_epoch())
    .count();
}

struct Stats
{
  double median, min, max;
  size_t count;
};

Stats Summarize(std::vector<double> v)
{
  std::sort(v.begin(), v.end());
  size_t n = v.size();
  double med = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  return { med, v.front(), v.back(), n };
}

void PrintStats(const char* name, const Stats& s, bool last)
{
  std::printf("  \"%s\": {\"median_ms\": %.4f, \"min_ms\": %.4f, \"max_ms\": %.4f, \"samples\": %zu}%s\n",
    name, s.median, s.min, s.max, s.count, last ? "" : ",");
}
}

int main(int argc, char** argv)
{
  if (argc < 2)
  {
    std::fprintf(stderr, "usage: %s FILE.stm [REPEATS] [DECODER_THREADS]\n", argv[0]);
    return 2;
  }
  const char* path = argv[1];
  const int repeats = argc > 2 ? std::atoi(argv[2]) : 5;
  const int threads = argc > 3 ? std::atoi(argv[3]) : 1;

  std::vector<double> openMs;
  for (int r = 0; r < repeats; r++)
  {
    vtkNew<vtkSTMReader> reader;
    reader->SetFileName(path);
    double t0 = Now();
    reader->UpdateInformation();
    openMs.push_back(Now() - t0);
    if (reader->GetNumberOfFrames() == 0)
      return 1; // the reader printed why
  }

  vtkNew<vtkSTMReader> reader;
  reader->SetFileName(path);
  reader->SetDecoderThreads(threads);
  reader->UpdateInformation();
  vtkInformation* info = reader->GetOutputInformation(0);
  const int numTimes = info->Length(vtkStreamingDemandDrivenPipeline::TIME_STEPS());
  const double* times = info->Get(vtkStreamingDemandDrivenPipeline::TIME_STEPS());

  // The first frame of each segment, from the field data of a pass over all frames.
  std::vector<int> segmentOf(numTimes);
  for (int f = 0; f < numTimes; f++)
  {
    reader->UpdateTimeStep(times[f]);
    segmentOf[f] = static_cast<int>(
      reader->GetOutput()->GetFieldData()->GetArray("stm_segment")->GetTuple1(0));
  }
  std::vector<int> first, count;
  for (int f = 0; f < numTimes; f++)
  {
    if (f == 0 || segmentOf[f] != segmentOf[f - 1])
    {
      first.push_back(f);
      count.push_back(0);
    }
    count.back()++;
  }
  const int numSegments = static_cast<int>(first.size());

  std::vector<double> coldMs, warmMs;
  for (int r = 0; r < repeats; r++)
  {
    for (int s = 0; s < numSegments; s++)
    {
      // Cold: coming from another segment (the previous one, or the last for s = 0).
      // With one segment, a fresh reader (opened untimed) whose segment is not decoded.
      int prev = s > 0 ? s - 1 : numSegments - 1;
      double t0;
      if (numSegments > 1)
      {
        reader->UpdateTimeStep(times[first[prev]]);
        t0 = Now();
        reader->UpdateTimeStep(times[first[s] + count[s] / 2]);
        coldMs.push_back(Now() - t0);
      }
      else
      {
        vtkNew<vtkSTMReader> fresh;
        fresh->SetFileName(path);
        fresh->SetDecoderThreads(threads);
        fresh->UpdateInformation();
        t0 = Now();
        fresh->UpdateTimeStep(times[first[s] + count[s] / 2]);
        coldMs.push_back(Now() - t0);
        reader->UpdateTimeStep(times[first[s] + count[s] / 2]);
      }
      // Warm: the other frames of the segment just decoded.
      for (int k = 0; k < count[s]; k++)
      {
        if (k == count[s] / 2)
          continue;
        t0 = Now();
        reader->UpdateTimeStep(times[first[s] + k]);
        warmMs.push_back(Now() - t0);
      }
    }
  }

  std::printf("{\n  \"file\": \"%s\",\n  \"frames\": %d,\n  \"vertices\": %lld,\n  \"segments\": %d,\n"
              "  \"decoder_threads\": %d,\n",
    path, numTimes, static_cast<long long>(reader->GetNumberOfVertices()), numSegments, threads);
  PrintStats("open", Summarize(openMs), false);
  PrintStats("cold_update", Summarize(coldMs), false);
  PrintStats("warm_update", Summarize(warmMs), true);
  std::printf("}\n");
  return 0;
}
