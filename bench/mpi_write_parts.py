"""mpi_write_parts.py: writes a partitioned dataset (.pstm) with the plugin's writer
under MPI (issue 16).  Not a test.

Run as `mpiexec -n N pvbatch mpi_write_parts.py --plugin P --file IN --out OUT.pstm`:
the script runs on rank 0, which opens IN with the reader (every rank reads its piece)
and calls SaveData(OUT.pstm): every rank encodes its piece to its own part.  --props
"NAME=VALUE;..." sets writer properties (numbers).  --report writes the wall time of
SaveData, the index's text and the parts' bytes as JSON.
"""
import argparse
import json
import os
import time


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--plugin", required=True)
    p.add_argument("--file", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--props", default="")
    p.add_argument("--report")
    a = p.parse_args()
    from paraview.simple import LoadPlugin, OpenDataFile, SaveData
    from paraview import servermanager
    LoadPlugin(a.plugin, remote=False)
    props = {}
    for kv in filter(None, a.props.split(";")):
        k, v = kv.split("=", 1)
        props[k] = float(v) if any(c in v for c in ".e") else int(v)
    proxy = OpenDataFile(a.file)
    t0 = time.perf_counter()
    SaveData(a.out, proxy=proxy, **props)
    seconds = time.perf_counter() - t0
    ranks = servermanager.ActiveConnection.GetNumberOfDataPartitions()
    if a.report:
        index = open(a.out).read() if os.path.exists(a.out) else ""
        base = os.path.dirname(os.path.abspath(a.out))
        parts = [l.split(" ", 3)[3] for l in index.splitlines() if l.startswith("part ")]
        json.dump({"ranks": ranks, "seconds": seconds, "props": props, "index": index,
                   "part_bytes": [os.path.getsize(os.path.join(base, q)) for q in parts]},
                  open(a.report, "w"), indent=1)


if __name__ == "__main__":
    main()
