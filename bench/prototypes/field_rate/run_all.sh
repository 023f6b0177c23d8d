#!/bin/sh
# Every figure of README.md, in order (about 5 minutes on 2 cores).  PY runs the numba
# scripts (a venv with numpy and numba); BENCH_PY has pystm, pysz and meshio.
set -e
cd "$(dirname "$0")"
export OPENBLAS_NUM_THREADS=1 NUMBA_NUM_THREADS=1
PY=${PY:-/work/fieldstudy-venv/bin/python}
BENCH_PY=${BENCH_PY:-/work/main/build/bench-venv/bin/python}
$BENCH_PY load.py /work/shared/data      # beam.npz
$BENCH_PY measure_real.py                # real.json: pystm and SZ3
$PY repro.py                             # repro.json
$PY explore_time.py                      # explore_time.json
$PY candidates.py                        # candidates_S_E_RF_ERROR.json
$PY adaptive.py                          # adaptive_S_E_RF_ERROR.json
$PY interp.py                            # interp_S_E_RF_ERROR.json
$PY lsblend.py                           # lsblend_S_E_RF_ERROR.json
$PY ctx2.py                              # ctx2_S_E_RF_ERROR.json
$PY bias.py                              # bias_S_E_RF_ERROR.json
$PY combos.py S E                        # combos_S_E.json
$PY mixing.py                            # mixing_S_E_RF_ERROR.json
$PY extra.py                             # extra_S_E_ERROR.json
$PY where_bits.py > where_bits.txt
$PY floor.py > /dev/null                 # floor.json
$PY causality.py > causality.txt
$PY summary.py > summary.md
