"""bench_mpi.py: the reader under MPI (issue 16, item 5).  Not a test.

Run by bench/run_bench_mpi.sh as `mpiexec -n N pvbatch --symmetric bench_mpi.py ...`:
every rank opens the .stm file with the STMReader proxy and updates it to --steps time
steps spread over the file (its own piece: UPDATE_PIECE_NUMBER = rank of N), timing
each update; the first update includes the split of the cells (frame 0 decoded once).
Each rank reports its cells and points, the median and largest time of the updates
after the first, the bytes it read (rchar of /proc/self/io: every read the process
made between opening and the last update, so the Python modules it imported then are
in it too), its peak resident memory, and the vertex groups its decoder decoded and
skipped (a piece decodes only the groups of its points: stm_decoder_set_vertex_subset).  Rank 0 gathers the reports (mpi4py) and
writes them as JSON.
"""
import argparse
import json
import resource
import statistics
import time


def rchar():
    with open("/proc/self/io") as f:
        for line in f:
            if line.startswith("rchar:"):
                return int(line.split()[1])
    return 0


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--plugin", required=True)
    p.add_argument("--file", required=True)
    p.add_argument("--steps", type=int, default=8)
    p.add_argument("--out", required=True)
    a = p.parse_args()
    from mpi4py import MPI
    from paraview.simple import LoadPlugin, OpenDataFile
    comm = MPI.COMM_WORLD
    LoadPlugin(a.plugin, remote=False)
    read0 = rchar()
    t0 = time.perf_counter()
    proxy = OpenDataFile(a.file)
    times = list(proxy.TimestepValues)
    open_s = time.perf_counter() - t0
    picks = [times[(i * (len(times) - 1)) // max(a.steps - 1, 1)] for i in range(a.steps)]
    updates = []
    for t in picks:
        comm.Barrier()
        t0 = time.perf_counter()
        proxy.UpdatePipeline(t)
        updates.append(time.perf_counter() - t0)
    data = proxy.GetClientSideObject().GetOutputDataObject(0)
    proxy.UpdatePropertyInformation()  # the reader's own counts, on this rank
    report = {"rank": comm.Get_rank(), "cells": data.GetNumberOfCells(),
              "groups_decoded": int(proxy.GetProperty("DecodedGroups").GetData()),
              "groups_skipped": int(proxy.GetProperty("SkippedGroups").GetData()),
              "points": data.GetNumberOfPoints(), "open_s": open_s,
              "first_update_s": updates[0],
              "update_median_s": statistics.median(updates[1:]),
              "update_max_s": max(updates[1:]),
              "bytes_read": rchar() - read0,
              "peak_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024}
    reports = comm.gather(report, root=0)
    if comm.Get_rank() == 0:
        with open(a.out, "w") as f:
            json.dump({"ranks": comm.Get_size(), "file": a.file, "steps": a.steps,
                       "per_rank": reports}, f, indent=1)


if __name__ == "__main__":
    main()
