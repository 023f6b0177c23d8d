#!/usr/bin/env bash
# End-to-end test of the `stm` command-line tool on the real data (`bone`: 754
# vertices, 400 frames) and on bad inputs.
#
#   usage: cli_test.sh PATH/TO/stm PATH/TO/shared/data [PATH/TO/tests/data]
#
# The good path: encode (PC2, MDD, OBJ directory, OBJ glob), info, info --json,
# decode (PC2, OBJ directory, --frame), compare.  The bad inputs: each must exit with
# the expected non-zero status (1 usage, 2 data/IO; never a signal), print exactly one
# "stm: error:" line, and leave no output (nor a temporary OUTPUT.XXXXXXXX.partial)
# behind.
# With tests/data (the golden files of tests/make_test_files.c), also: every golden file
# that must fail makes `info` and `decode` fail with status 2, and every golden file
# that must decode decodes; and the bad encoder inputs of docs/robustness.md (one
# vertex, one frame, fewer frames than w, isolated vertices, two components,
# degenerate and duplicated vertices, zero vertices) either encode within the error
# bound or fail with status 2.
# Needs bash and python3.  Prints "N passed, M failed"; exits 1 if any failed.
# STM_CLI_TEST_VERBOSE=1 also prints the error message of every bad-input case.
set -u

if [ $# -ne 2 ] && [ $# -ne 3 ]; then
    echo "usage: $0 PATH/TO/stm PATH/TO/shared/data [PATH/TO/tests/data]" >&2
    exit 2
fi
GOLDEN=""
if [ $# -eq 3 ]; then
    GOLDEN=$(cd "$3" && pwd)
fi
STM=$(cd "$(dirname "$1")" && pwd)/$(basename "$1")
DATA=$2
BONE_OBJ=$DATA/bone/bone.obj
BONE_PC2=$DATA/bone/bone.pc2
if [ ! -x "$STM" ]; then
    echo "$0: $STM is not an executable" >&2
    exit 2
fi
if [ ! -f "$BONE_OBJ" ] || [ ! -f "$BONE_PC2" ]; then
    echo "$0: $DATA/bone/bone.{obj,pc2} not found" >&2
    exit 2
fi

WORK=$(mktemp -d "${TMPDIR:-/tmp}/stm_cli_test.XXXXXX")
trap 'rm -rf "$WORK"' EXIT
cd "$WORK" || exit 2

PASS=0
FAIL=0
RC=0

ok() {
    PASS=$((PASS + 1))
    echo "ok    $1"
}

not_ok() {
    FAIL=$((FAIL + 1))
    echo "FAIL  $1"
    shift
    for line in "$@"; do
        echo "      $line"
    done
    if [ -s stderr.txt ]; then
        sed 's/^/      stderr: /' stderr.txt | head -5
    fi
}

# run CMD ARGS...: runs with a time limit, stdout to stdout.txt, stderr to stderr.txt.
run() {
    timeout 300 "$@" >stdout.txt 2>stderr.txt
    RC=$?
}

# expect_ok NAME CMD ARGS...
expect_ok() {
    local name=$1
    shift
    run "$@"
    if [ "$RC" -eq 0 ]; then
        ok "$name"
    else
        not_ok "$name" "exit status $RC, expected 0" "command: $*"
    fi
}

# leftovers PATH...: prints each path, or temporary output of it, that exists (a
# dangling symbolic link too).  Every writer (libstm's encoder and the PC2, MDD and OBJ
# writers of anim_io) writes PATH.XXXXXXXX.partial, a file or, for OBJ frames, a
# directory; the names of the writers before issue 19 (PATH.partial, DIR.partial.N)
# are looked for too, so that a writer going back to them is caught.
leftovers() {
    local p q
    for p in "$@"; do
        p=${p%/}
        { [ -e "$p" ] || [ -L "$p" ]; } && echo "$p"
        for q in "$p".*.partial "$p".partial*; do
            { [ -e "$q" ] || [ -L "$q" ]; } && echo "$q"
        done
    done
}

# expect_fail NAME STATUS "OUTPUT PATHS" CMD ARGS...
expect_fail() {
    local name=$1 want=$2 outputs=$3
    shift 3
    # shellcheck disable=SC2086
    rm -rf $outputs
    run "$@"
    local errors left problems=()
    errors=$(grep -c '^stm: error: ' stderr.txt)
    # shellcheck disable=SC2086
    left=$(leftovers $outputs)
    if [ "$RC" -ge 124 ]; then
        problems+=("exit status $RC: a crash, a signal or a time-out")
    elif [ "$RC" -ne "$want" ]; then
        problems+=("exit status $RC, expected $want")
    fi
    [ "$errors" -eq 1 ] || problems+=("$errors 'stm: error:' lines on stderr, expected 1")
    [ "$(wc -l <stderr.txt)" -le 3 ] || problems+=("more than 3 lines on stderr")
    [ -z "$left" ] || problems+=("output left behind: $left")
    if grep -q -e 'Sanitizer' -e 'Segmentation fault' -e 'core dumped' stderr.txt; then
        problems+=("crash report on stderr")
    fi
    if [ ${#problems[@]} -eq 0 ]; then
        ok "$name"
        if [ -n "${STM_CLI_TEST_VERBOSE:-}" ]; then
            sed 's/^/      /' stderr.txt
        fi
    else
        not_ok "$name" "${problems[@]}" "command: $*"
    fi
}

# check NAME CONDITION-COMMAND...: passes when the command succeeds.
check() {
    local name=$1
    shift
    if "$@" >check.txt 2>&1; then
        ok "$name"
    else
        not_ok "$name" "$(head -5 check.txt)"
    fi
}

# A helper for binary files and JSON checks.
cat >helper.py <<'PYEOF'
import json, math, os, struct, sys

def read_pc2(path):
    with open(path, "rb") as f:
        data = f.read()
    sig, version, points, start, rate, samples = struct.unpack("<12siiffi", data[:32])
    assert sig == b"POINTCACHE2\0", sig
    return points, start, rate, samples, data[32:]

def write_pc2(path, points, start, rate, samples, body):
    with open(path, "wb") as f:
        f.write(struct.pack("<12siiffi", b"POINTCACHE2\0", 1, points, start, rate, samples))
        f.write(body)

cmd, args = sys.argv[1], sys.argv[2:]
if cmd == "pc2-to-mdd":  # SRC DST: same frames, times 0, 1/25, 2/25, ...
    points, start, rate, samples, body = read_pc2(args[0])
    floats = struct.unpack("<%df" % (len(body) // 4), body)
    with open(args[1], "wb") as f:
        f.write(struct.pack(">ii", samples, points))
        f.write(struct.pack(">%df" % samples, *[i / 25.0 for i in range(samples)]))
        f.write(struct.pack(">%df" % len(floats), *floats))
elif cmd == "pc2-nan":  # SRC DST FRAME VERTEX VALUE
    points, start, rate, samples, body = read_pc2(args[0])
    body = bytearray(body)
    frame, vertex, value = int(args[2]), int(args[3]), float(args[4])
    struct.pack_into("<f", body, (frame * points + vertex) * 12 + 4, value)
    write_pc2(args[1], points, start, rate, samples, bytes(body))
elif cmd == "pc2-patch":  # SRC DST FIELD VALUE  (field: sig, version, points, samples, cut)
    points, start, rate, samples, body = read_pc2(args[0])
    field, value = args[2], args[3]
    version = 1
    if field == "version": version = int(value)
    if field == "points": points = int(value)
    if field == "samples": samples = int(value)
    if field == "cut": body = body[: len(body) - int(value)]
    with open(args[1], "wb") as f:
        sig = b"POINTCACHX2\0" if field == "sig" else b"POINTCACHE2\0"
        f.write(struct.pack("<12siiffi", sig, version, points, start, rate, samples))
        f.write(body)
elif cmd == "pc2-prefix":  # SRC DST FRAMES
    points, start, rate, samples, body = read_pc2(args[0])
    n = int(args[2])
    write_pc2(args[1], points, start, rate, n, body[: n * points * 12])
elif cmd == "pc2-header":  # FILE -> "points start rate samples"
    points, start, rate, samples, body = read_pc2(args[0])
    assert len(body) == points * samples * 12, "size"
    print(points, start, rate, samples)
elif cmd == "pc2-frame-equals":  # A.pc2 FRAME B.pc2 (one sample): frame FRAME of A == B
    pa, _, _, sa, ba = read_pc2(args[0])
    pb, _, _, sb, bb = read_pc2(args[2])
    f = int(args[1])
    assert pa == pb and sb == 1, (pa, pb, sb)
    assert ba[f * pa * 12:(f + 1) * pa * 12] == bb, "frame differs"
elif cmd == "stm-flip-segment-byte":  # SRC DST: flip one byte inside the first SEGM body
    data = bytearray(open(args[0], "rb").read())
    header_size = struct.unpack_from("<I", data, 12)[0]
    assert data[header_size:header_size + 4] == b"CONN"
    conn_body = struct.unpack_from("<Q", data, header_size + 8)[0]
    segm = header_size + 24 + conn_body
    assert data[segm:segm + 4] == b"SEGM"
    data[segm + 24 + 100] ^= 0x5A
    open(args[1], "wb").write(bytes(data))
elif cmd == "stm-set-vertices":  # SRC DST V: the header's vertex count, its CRC redone
    import zlib
    data = bytearray(open(args[0], "rb").read())
    header_size = struct.unpack_from("<I", data, 12)[0]  # docs/format.md
    struct.pack_into("<I", data, 20, int(args[2]))
    struct.pack_into("<I", data, header_size - 4, zlib.crc32(bytes(data[:header_size - 4])))
    open(args[1], "wb").write(bytes(data))
elif cmd == "cut":  # SRC DST BYTES: keep the first BYTES bytes (negative: drop from the end)
    data = open(args[0], "rb").read()
    n = int(args[2])
    open(args[1], "wb").write(data[:n])
elif cmd == "obj-edit":  # SRC DST MODE: vertex-count / faces / nan / bad-index / bad-number
    lines = open(args[0]).read().splitlines()
    mode = args[2]
    out = []
    done = False
    for line in lines:
        if not done and mode == "faces" and line.startswith("f "):
            a, b, c = line.split()[1:4]
            line = "f %s %s %s" % (a, c, b)
            done = True
        elif not done and mode == "nan" and line.startswith("v "):
            line = "v nan 0 0"
            done = True
        elif not done and mode == "inf" and line.startswith("v "):
            line = "v 0 inf 0"
            done = True
        elif not done and mode == "bad-index" and line.startswith("f "):
            line = "f 1 2 99999"
            done = True
        elif not done and mode == "bad-number" and line.startswith("v "):
            line = "v 0 1.2.3 0"
            done = True
        out.append(line)
    if mode == "vertex-count":
        out.append("v 0 0 0")
    if mode == "bom-start":  # a UTF-8 byte order mark right before the first 'v' line
        out = [line for line in out if not line.startswith("#")]
        out[0] = "\ufeff" + out[0]
    if mode == "bom-middle":  # the same mark before the 10th 'v' line
        vs = [i for i, line in enumerate(out) if line.startswith("v ")]
        out[vs[9]] = "\ufeff" + out[vs[9]]
    open(args[1], "w", encoding="utf-8").write("\n".join(out) + "\n")
elif cmd == "info-json":  # FILE V F: check the stable keys and their consistency
    j = json.load(open(args[0]))
    V, F = int(args[1]), int(args[2])
    for key, typ in [("vertices", int), ("frames", int), ("bytes", int), ("bpvf", float),
                     ("segments", list), ("truncated", bool), ("format_version", str),
                     ("cells", int), ("params", dict), ("connectivity_encoding", int)]:
        assert key in j, "missing key " + key
        assert isinstance(j[key], typ) or (typ is float and isinstance(j[key], int)), key
    assert j["vertices"] == V and j["frames"] == F, (j["vertices"], j["frames"])
    assert j["bytes"] == os.path.getsize(args[3]), "bytes"
    assert abs(j["bpvf"] - 8.0 * j["bytes"] / (V * F)) < 1e-9, "bpvf"
    assert j["truncated"] is (len(args) > 4 and args[4] == "truncated"), "truncated flag"
    assert 1 <= j["connectivity_encoding"] <= 4, "connectivity_encoding"
    nxt = 0
    for s in j["segments"]:
        for key in ("first_frame", "last_frame", "bytes", "case", "groups"):
            assert key in s, "segment key " + key
        assert s["first_frame"] == nxt, "segments not contiguous"
        assert s["last_frame"] >= s["first_frame"]
        nxt = s["last_frame"] + 1
        assert sum(g["vertices"] for g in s["groups"]) == V, "group vertices"
        assert all(g["components"] >= 0 for g in s["groups"])
    assert nxt == F, "segments cover %d of %d frames" % (nxt, F)
    # Cases: 0 for fixed blocks; 1-4 (Section 4.5) for the adaptive mode, where case
    # IV only follows a segment of case III or IV (it reuses that grouping).
    cases = [s["case"] for s in j["segments"]]
    if j["params"]["mode"] in (0, 2):  # fixed blocks, long blocks
        assert set(cases) == {0}, cases
    else:
        assert all(1 <= c <= 4 for c in cases), cases
        assert all(c != 4 or (i > 0 and cases[i - 1] in (3, 4)) for i, c in enumerate(cases)), cases
    assert sum(s["bytes"] for s in j["segments"]) < j["bytes"]
    assert "omega" in j["params"] and "mode" in j["params"], "params"
elif cmd == "compare-json":  # FILE MAX_KG [sted|nosted]
    j = json.load(open(args[0]))
    for key in ("kg_percent", "sted", "max_abs_error", "bbox_diagonal", "max_rel_error",
                "vertices", "frames"):
        assert key in j, "missing key " + key
    assert 0 <= j["kg_percent"] <= float(args[1]), j["kg_percent"]
    if args[2] == "sted":
        assert isinstance(j["sted"], float) and j["sted"] >= 0, j["sted"]
        # The normal error, from the same cells: angles in [0, 180], every vertex on
        # a face counted or degenerate in every frame.
        mean, p95, top = j["normal_mean_deg"], j["normal_p95_deg"], j["normal_max_deg"]
        assert all(isinstance(x, float) for x in (mean, p95, top)), (mean, p95, top)
        assert 0 <= mean <= top <= 180 and 0 <= p95 <= top, (mean, p95, top)
        assert (j["normal_counted"] + j["normal_degenerate"] ==
                (j["vertices"] - j["normal_faceless"]) * j["frames"]), j
    else:
        assert j["sted"] is None, j["sted"]
        for key in ("normal_mean_deg", "normal_p95_deg", "normal_max_deg", "normal_counted"):
            assert j[key] is None, (key, j[key])
    assert j["max_abs_error"] >= 0 and j["bbox_diagonal"] > 0
elif cmd == "synth":  # KIND OBJ PC2: a small animation with one oddity (see below)
    kind, obj, pc2 = args
    nx, ny, frames = 6, 5, 12
    verts, faces = [], []
    for j in range(ny):
        for i in range(nx):
            verts.append((i / nx, j / ny))
    for j in range(ny - 1):
        for i in range(nx - 1):
            v = j * nx + i
            faces += [(v, v + 1, v + nx), (v + 1, v + nx + 1, v + nx)]
    def pos(x, y, f):
        t = f / 10.0
        return (x + 0.1 * t, y, 0.2 * math.sin(6 * x + t) * math.cos(3 * y - 0.5 * t))
    if kind == "one-frame": frames = 1
    if kind == "three-frames": frames = 3
    if kind == "isolated": verts += [(3.0, 3.0), (4.0, -1.0)]
    if kind == "two-components":
        n = len(verts)
        verts += [(x + 2.0, y) for x, y in verts]
        faces += [(a + n, b + n, c + n) for a, b, c in faces]
    if kind == "degenerate": faces[0] = (faces[0][0], faces[0][0], faces[0][1]); faces[1] = (7, 7, 7)
    if kind == "duplicated":
        n = len(verts)
        verts += list(verts)
        faces += [(a + n, b + n, c + n) for a, b, c in faces[:4]]
    if kind == "one-vertex": verts, faces = [(0.5, 0.5)], []
    if kind == "zero-vertices": verts, faces = [], []
    with open(obj, "w") as f:
        for x, y in verts:
            f.write("v %r %r %r\n" % pos(x, y, 0))
        for a, b, c in faces:
            f.write("f %d %d %d\n" % (a + 1, b + 1, c + 1))
    body = b"".join(struct.pack("<3f", *pos(x, y, fr)) for fr in range(frames) for x, y in verts)
    write_pc2(pc2, len(verts), 0.0, 1.0, frames, body)
elif cmd == "roundtrip-json":  # FILE MAX_KG: KG within bound, or no KG and a tiny error
    j = json.load(open(args[0]))
    if j["kg_percent"] is None:
        assert j["max_abs_error"] <= 1e-4 * (1 + j["bbox_diagonal"]), j["max_abs_error"]
    else:
        assert 0 <= j["kg_percent"] <= float(args[1]), j["kg_percent"]
else:
    sys.exit("unknown helper command " + cmd)
PYEOF
py() { python3 "$WORK/helper.py" "$@"; }

echo "== stm $("$STM" --version 2>&1)"

# ---------------------------------------------------------------------------------
# The good path on bone
# ---------------------------------------------------------------------------------
expect_ok "--version" "$STM" --version
check "--version names the version" grep -q '^stm [0-9]' stdout.txt
expect_ok "help" "$STM" help
for c in encode decode info compare; do
    expect_ok "$c --help" "$STM" "$c" --help
    check "$c --help prints a usage" grep -q "^usage: stm $c" stdout.txt
    expect_ok "help $c" "$STM" help "$c"
done

expect_ok "encode PC2" "$STM" encode --mesh "$BONE_OBJ" "$BONE_PC2" -o bone.stm
check "encode wrote bone.stm" test -s bone.stm
check "no temporary file of bone.stm left" bash -c '[ -z "$(ls bone.stm*.partial 2>/dev/null)" ]'
check "encode summary line" grep -E -q '400 frames, 754 vertices, [0-9]+ bytes, [0-9.]+ bpvf' stdout.txt
check "encode reports the vertex normals of the visual default" \
    grep -E -q 'STED 0\.0[0-9]+ .*vertex normals [0-9.]+ deg mean' stdout.txt

expect_ok "encode with every parameter flag" "$STM" encode --mesh "$BONE_OBJ" "$BONE_PC2" \
    -o params.stm --mode fixed --block 40 --omega 0.999 --quant-bits 12 --threads 2 \
    --zlib-level 9 --w 5 --gamma-init 20 --gamma-max 50 --groups 4 --rho 0.2 --eta 2 \
    --lambda 0 --quiet
expect_ok "info --json of the parameter run" "$STM" info params.stm --json
check "parameters recorded" python3 -c "
import json; p = json.load(open('stdout.txt'))['params']
assert p['block_frames'] == 40 and p['quant_bits'] == 12 and p['zlib_level'] == 9, p
assert abs(p['omega'] - 0.999) < 1e-12, p"

expect_ok "info" "$STM" info bone.stm
check "info shows the vertices" grep -E -q '^vertices: +754' stdout.txt
check "info shows the frames" grep -E -q '^frames: +400' stdout.txt
check "info shows bpvf" grep -E -q '^bpvf: ' stdout.txt
check "info names the visual default" grep -E -q '^rate control: +the visual default' stdout.txt
check "info names the connectivity's encoding" \
    grep -E -q '^connectivity: +encoding 4 \(the order-keeping traversal coder\)' stdout.txt

expect_ok "info --json" "$STM" info bone.stm --json
cp stdout.txt info.json
check "info --json is valid JSON" python3 -m json.tool info.json
check "info --json keys and consistency" py info-json info.json 754 400 bone.stm
check "info --json: the visual default" python3 -c "
import json; j = json.load(open('info.json'))
assert j['rate_control'] == 'visual' and j['params']['target_kg'] == 0, j['rate_control']"
expect_ok "encode at --target-kg 0.5" "$STM" encode --mesh "$BONE_OBJ" "$BONE_PC2" -o kg.stm \
    --target-kg 0.5 --quiet
expect_ok "info --json of the KG encode" "$STM" info kg.stm --json
check "info --json: a KG target" python3 -c "
import json; j = json.load(open('stdout.txt'))
assert j['rate_control'] == 'kg' and j['params']['target_kg'] == 0.5, j['rate_control']"
expect_fail "--target-normal with --max-error is refused" 2 "refused.stm" "$STM" encode \
    --mesh "$BONE_OBJ" "$BONE_PC2" -o refused.stm --max-error 0.01 --target-normal 1
check "the refusal names target_normal" grep -q 'target_normal' stderr.txt

expect_ok "encode --reorder 2 at --target-kg 0.5" "$STM" encode --mesh "$BONE_OBJ" "$BONE_PC2" \
    -o reorder.stm --target-kg 0.5 --reorder 2 --quiet
expect_ok "info --json of the reordered encode" "$STM" info reorder.stm --json
check "--reorder 2: recorded, format 1.8, the original ids, connectivity under 3 bits per triangle" python3 -c "
import json; j = json.load(open('stdout.txt'))
assert j['params']['reorder'] == 2 and j['format_version'] == '1.8', j['format_version']
assert j['connectivity_encoding'] == 3, j['connectivity_encoding']
names = sorted(a['name'] for a in j['arrays'])
assert names == ['stm_original_cell_ids', 'stm_original_point_ids'], names
assert 8 * (j['connectivity_bytes'] - 40) <= 3 * 1504, j['connectivity_bytes']"
expect_ok "decode the reordered file to OBJ" "$STM" decode reorder.stm --frame 0 -o reorder0.obj
check "the reordered OBJ has every face" bash -c '[ "$(grep -c "^f " reorder0.obj)" -eq 1504 ]'
expect_ok "compare the input with the --reorder 2 file" "$STM" compare "$BONE_PC2" reorder.stm --json
check "compare maps the original ids back: KG and STED as the encoder measured them" python3 -c "
import json; j = json.load(open('stdout.txt'))
assert j['kg_percent'] <= 0.5 * 1.001 and j['sted'] < 0.05, j"
expect_ok "encode --reorder 1" "$STM" encode --mesh "$BONE_OBJ" "$BONE_PC2" -o reorder1.stm \
    --target-kg 0.5 --reorder 1 --quiet
expect_ok "compare the input with the --reorder 1 file" "$STM" compare "$BONE_PC2" reorder1.stm
check "compare warns that a --reorder 1 file keeps no ids" grep -q 'keeps no original ids' stderr.txt
expect_fail "--reorder 3 is refused" 1 "refused.stm" "$STM" encode \
    --mesh "$BONE_OBJ" "$BONE_PC2" -o refused.stm --reorder 3
check "the refusal names reorder" grep -q 'reorder' stderr.txt

expect_ok "decode to PC2" "$STM" decode bone.stm -o bone_dec.pc2
check "decoded PC2 header" bash -c "[ \"\$(python3 '$WORK/helper.py' pc2-header bone_dec.pc2)\" = '754 0.0 1.0 400' ]"
check "no temporary file of bone_dec.pc2 left" bash -c '[ -z "$(ls -d bone_dec.pc2.*.partial bone_dec.pc2.partial* 2>/dev/null)" ]'

expect_ok "decode to an OBJ directory" "$STM" decode bone.stm -o objs/
check "400 OBJ frames" bash -c '[ "$(ls objs | wc -l)" -eq 400 ] && [ -f objs/frame_00000.obj ] && [ -f objs/frame_00399.obj ]'
check "OBJ frames have the faces" bash -c '[ "$(grep -c "^f " objs/frame_00123.obj)" -eq 1504 ]'

expect_ok "decode with 2 threads" "$STM" decode bone.stm --threads 2 -o bone_dec2.pc2
check "2 decoder threads write the same PC2" cmp -s bone_dec.pc2 bone_dec2.pc2

expect_ok "decode --frame to PC2" "$STM" decode bone.stm --frame 123 -o frame123.pc2
check "one-sample PC2 holds frame 123" py pc2-frame-equals bone_dec.pc2 123 frame123.pc2
check "one-sample PC2 header" bash -c "python3 '$WORK/helper.py' pc2-header frame123.pc2 | grep -q '^754 123.0 1.0 1$'"
expect_ok "decode --frame to OBJ" "$STM" decode bone.stm --frame 399 -o frame399.obj
check "one OBJ frame" bash -c '[ "$(grep -c "^v " frame399.obj)" -eq 754 ] && cmp -s frame399.obj objs/frame_00399.obj'

expect_ok "compare PC2 with .stm (STED from the .stm cells)" "$STM" compare "$BONE_PC2" bone.stm --json
cp stdout.txt compare.json
check "compare --json is valid JSON" python3 -m json.tool compare.json
check "compare --json values" py compare-json compare.json 50 sted
expect_ok "compare text" "$STM" compare "$BONE_PC2" bone.stm
check "compare prints KG, STED, normals, max error" bash -c 'grep -q "^KG error:" stdout.txt && grep -q "^STED:" stdout.txt && grep -q "^normals:    mean [0-9.]*, p95 [0-9.]*, max [0-9.]* degrees" stdout.txt && grep -q "^max error:" stdout.txt'
expect_ok "compare PC2 with PC2 (no cells)" "$STM" compare "$BONE_PC2" bone_dec.pc2 --json
check "STED unavailable without cells" py compare-json stdout.txt 50 nosted
expect_ok "compare PC2 with PC2 --mesh" "$STM" compare "$BONE_PC2" bone_dec.pc2 --mesh "$BONE_OBJ" --json
check "STED with --mesh" py compare-json stdout.txt 50 sted
expect_ok "compare decoded PC2 with .stm is exact" "$STM" compare bone_dec.pc2 bone.stm --json
check "decoded PC2 equals the .stm" python3 -c "
import json; j = json.load(open('stdout.txt'))
assert j['max_abs_error'] == 0 and j['kg_percent'] == 0, j
assert j['normal_max_deg'] == 0 and j['normal_counted'] == j['vertices'] * j['frames'], j"

# Other input formats.
py pc2-to-mdd "$BONE_PC2" bone.mdd
expect_ok "encode MDD" "$STM" encode --mesh "$BONE_OBJ" bone.mdd -o bone_mdd.stm
expect_ok "info of the MDD encoding" "$STM" info bone_mdd.stm --json
check "MDD times recorded" python3 -c "
import json; j = json.load(open('stdout.txt'))
assert abs(j['last_time'] - 399 / 25.0) < 1e-5, j['last_time']"
expect_ok "compare MDD with its encoding" "$STM" compare bone.mdd bone_mdd.stm --json
check "MDD encoding error is small" py compare-json stdout.txt 50 sted

expect_ok "encode an OBJ directory" "$STM" encode objs -o objs.stm
expect_ok "encode an OBJ glob" "$STM" encode 'objs/frame_001*.obj' -o glob.stm
expect_ok "info of the glob encoding" "$STM" info glob.stm --json
check "glob encoding has 100 frames" python3 -c "
import json; j = json.load(open('stdout.txt')); assert j['frames'] == 100 and j['cells'] == 1504, j"

# A truncated .stm: the complete segments decode, with a warning.  (Fixed blocks of
# 25 frames: the default long block holds all 400 frames of bone in one segment.)
expect_ok "encode in fixed blocks" "$STM" encode --mesh "$BONE_OBJ" "$BONE_PC2" -o blocks.stm --mode fixed --quiet
size=$(wc -c <blocks.stm)
py cut blocks.stm cut.stm $((size / 2))
expect_ok "info of a truncated .stm" "$STM" info cut.stm --json
check "truncated flag" python3 -c "
import json; j = json.load(open('stdout.txt')); assert j['truncated'] is True and 0 < j['frames'] < 400, j"
expect_ok "decode a truncated .stm" "$STM" decode cut.stm -o cut.pc2
check "truncation warning" grep -q '^stm: warning: .*truncated' stderr.txt
check "the complete frames are decoded" bash -c "python3 '$WORK/helper.py' pc2-header cut.pc2 | awk '{ exit !(\$4 > 0 && \$4 < 400) }'"

# Safe output (issue 19 rows 7 and 8): each writer has a temporary file of its own,
# created exclusively, never through a symbolic link.  Two decodes of one output at
# once both succeed and leave one complete file; a link planted at the output is
# replaced, its target untouched; one planted at the old fixed temporary name
# (OUT.partial) is never opened.
run "$STM" decode bone.stm -o same.pc2 --quiet &
pid_a=$!
"$STM" decode bone.stm -o same.pc2 --quiet >stdout2.txt 2>stderr2.txt
rc_b=$?
wait $pid_a
rc_a=$?
check "two decodes of one output at once both succeed" test "$rc_a" -eq 0 -a "$rc_b" -eq 0
check "the output of the two decodes is complete" cmp same.pc2 bone_dec.pc2
check "and nothing of either is left" bash -c '[ -z "$(ls -d same.pc2.*.partial 2>/dev/null)" ]'
echo precious >victim.txt
for out in linked.pc2 linked.obj linked.stm; do
    rm -f "$out" && ln -s victim.txt "$out"
    case $out in
        *.stm) expect_ok "encode to a symbolic link" "$STM" encode --mesh "$BONE_OBJ" "$BONE_PC2" -o "$out" --quiet ;;
        *.obj) expect_ok "decode --frame to a symbolic link" "$STM" decode bone.stm --frame 3 -o "$out" ;;
        *) expect_ok "decode to a symbolic link" "$STM" decode bone.stm -o "$out" --quiet ;;
    esac
    check "$out is now a file and victim.txt untouched" bash -c "[ ! -L $out ] && [ -s $out ] && [ \"\$(cat victim.txt)\" = precious ]"
done
check "decode through a replaced link gives the whole file" cmp linked.pc2 bone_dec.pc2
ln -s victim.txt planted.pc2.partial
expect_ok "decode with a link planted at OUT.partial" "$STM" decode bone.stm -o planted.pc2 --quiet
check "the planted link's target is untouched" bash -c '[ "$(cat victim.txt)" = precious ] && [ -L planted.pc2.partial ] && cmp -s planted.pc2 bone_dec.pc2'
rm -f planted.pc2.partial

# A long input (over 1000 frames) shows progress on a non-TTY stderr, not with --quiet.
python3 - "$BONE_PC2" long.pc2 <<'PYEOF'
import struct, sys
data = open(sys.argv[1], "rb").read()
sig, version, points, start, rate, samples = struct.unpack("<12siiffi", data[:32])
body = data[32:] * 3
open(sys.argv[2], "wb").write(struct.pack("<12siiffi", sig, version, points, start, rate,
                                          samples * 3) + body)
PYEOF
expect_ok "encode 1200 frames" "$STM" encode --mesh "$BONE_OBJ" long.pc2 -o long.stm
check "progress lines" grep -q 'encoding: frame .*/1200' stderr.txt
expect_ok "encode 1200 frames --quiet" "$STM" encode --quiet --mesh "$BONE_OBJ" long.pc2 -o long.stm
check "no progress with --quiet" test ! -s stderr.txt

# SIGINT, SIGTERM and SIGHUP during encode and decode (issue 19 row 12): the handler
# removes the temporary output and exits with 128 + the signal, and neither the output
# nor a temporary file of it is left.
#
# interrupt_test NAME SIGNAL STATUS OUT CMD ARGS...: starts CMD in a job of its own (a
# shell without job control would start it with SIGINT ignored, which the tool keeps),
# waits until a temporary output of OUT exists, stops it (SIGSTOP: it cannot finish
# meanwhile), sends SIGNAL, lets it go on (SIGCONT) and checks what it left.
interrupt_test() {
    local name=$1 sig=$2 want=$3 out=${4%/} pid i state temp problems=()
    shift 4
    rm -rf "$out" "$out".*.partial
    set -m
    "$@" >stdout.txt 2>stderr.txt &
    pid=$!
    set +m
    for i in $(seq 1 3000); do
        temp=$(ls -d "$out".*.partial 2>/dev/null)
        [ -n "$temp" ] && break
        sleep 0.01
    done
    kill -STOP "$pid" 2>/dev/null
    for i in $(seq 1 500); do # the stop takes effect asynchronously
        state=$(awk '{ print $3 }' "/proc/$pid/stat" 2>/dev/null)
        [ "$state" = R ] || [ "$state" = S ] || [ "$state" = D ] || break
        sleep 0.01
    done
    kill -"$sig" "$pid" 2>/dev/null
    kill -CONT "$pid" 2>/dev/null
    wait "$pid"
    RC=$?
    [ -n "$temp" ] || problems+=("no temporary output of $out appeared")
    [ "$state" = T ] || problems+=("not running when stopped (state '$state'): too fast an input?")
    [ "$RC" -eq "$want" ] || problems+=("exit status $RC, expected $want")
    [ -z "$(leftovers "$out")" ] || problems+=("left behind: $(leftovers "$out")")
    grep -q "^stm: error: interrupted by SIG$sig\$" stderr.txt || problems+=("no 'interrupted by SIG$sig' line")
    if [ ${#problems[@]} -eq 0 ]; then
        ok "$name"
    else
        not_ok "$name" "${problems[@]}" "command: $*"
    fi
}
python3 - long.pc2 big.pc2 <<'PYEOF'
import struct, sys
data = open(sys.argv[1], "rb").read()
sig, version, points, start, rate, samples = struct.unpack("<12siiffi", data[:32])
open(sys.argv[2], "wb").write(struct.pack("<12siiffi", sig, version, points, start, rate,
                                          samples * 6) + data[32:] * 6)
PYEOF
expect_ok "encode 7200 frames (for the decodes to interrupt)" \
    "$STM" encode --mesh "$BONE_OBJ" big.pc2 -o big.stm --codec paper --mode fixed --quiet
interrupt_test "SIGINT during encode: exit 130, nothing left" INT 130 int.stm \
    "$STM" encode --mesh "$BONE_OBJ" big.pc2 -o int.stm
interrupt_test "SIGTERM during encode: exit 143, nothing left" TERM 143 term.stm \
    "$STM" encode --mesh "$BONE_OBJ" big.pc2 -o term.stm --quiet
interrupt_test "SIGHUP during encode: exit 129, nothing left" HUP 129 hup.stm \
    "$STM" encode --mesh "$BONE_OBJ" big.pc2 -o hup.stm --quiet --mode fixed
interrupt_test "SIGINT during decode to PC2: exit 130, nothing left" INT 130 int.pc2 \
    "$STM" decode big.stm -o int.pc2
interrupt_test "SIGTERM during decode to OBJ frames: exit 143, nothing left" TERM 143 int_dir/ \
    "$STM" decode big.stm -o int_dir/ --quiet
# A job started with SIGINT ignored (no job control) keeps ignoring it.
"$STM" decode long.stm -o ignored_dir/ --quiet >stdout.txt 2>stderr.txt &
pid=$!
for i in $(seq 1 3000); do [ -n "$(ls -d ignored_dir.*.partial 2>/dev/null)" ] && break; sleep 0.01; done
kill -INT "$pid" 2>/dev/null
wait "$pid"
check "a decode started with SIGINT ignored keeps ignoring it and finishes" \
    bash -c "[ $? -eq 0 ] && [ \"\$(ls ignored_dir | wc -l)\" -eq 1200 ]"
rm -rf ignored_dir big.pc2

# ---------------------------------------------------------------------------------
# Usage errors: exit 1
# ---------------------------------------------------------------------------------
expect_fail "no command" 1 "" "$STM"
expect_fail "unknown command" 1 "" "$STM" frobnicate
expect_fail "unknown option" 1 "out.stm" "$STM" encode --mesh "$BONE_OBJ" "$BONE_PC2" -o out.stm --bogus
expect_fail "encode without -o" 1 "" "$STM" encode --mesh "$BONE_OBJ" "$BONE_PC2"
expect_fail "encode without input" 1 "out.stm" "$STM" encode -o out.stm
expect_fail "encode two inputs" 1 "out.stm" "$STM" encode "$BONE_PC2" "$BONE_PC2" -o out.stm
expect_fail "encode PC2 without --mesh" 1 "out.stm" "$STM" encode "$BONE_PC2" -o out.stm
expect_fail "option missing its value" 1 "out.stm" "$STM" encode --mesh "$BONE_OBJ" "$BONE_PC2" -o out.stm --omega
expect_fail "non-numeric parameter" 1 "out.stm" "$STM" encode --mesh "$BONE_OBJ" "$BONE_PC2" -o out.stm --groups many
expect_fail "parameter out of range" 1 "out.stm" "$STM" encode --mesh "$BONE_OBJ" "$BONE_PC2" -o out.stm --omega 1.5
expect_fail "non-integral integer parameter" 1 "out.stm" "$STM" encode --mesh "$BONE_OBJ" "$BONE_PC2" -o out.stm --block 2.5
expect_ok "--mode adaptive" "$STM" encode --mesh "$BONE_OBJ" "$BONE_PC2" -o adaptive.stm --mode adaptive --quiet
expect_ok "info --json of the adaptive run" "$STM" info adaptive.stm --json
cp stdout.txt adaptive.json
check "adaptive segments carry cases 1-4 and their groups" py info-json adaptive.json 754 400 adaptive.stm
expect_ok "info of the adaptive run shows the cases" "$STM" info adaptive.stm
check "info prints a case column" grep -q 'case' stdout.txt
expect_fail "--mode typo" 1 "out.stm" "$STM" encode --mesh "$BONE_OBJ" "$BONE_PC2" -o out.stm --mode fast
expect_fail "--mesh with OBJ frames" 1 "out.stm" "$STM" encode --mesh "$BONE_OBJ" objs -o out.stm
expect_fail "decode without -o" 1 "" "$STM" decode bone.stm
expect_fail "decode to an unknown extension" 1 "out.xyz" "$STM" decode bone.stm -o out.xyz
expect_fail "decode every frame to one .obj" 1 "out.obj" "$STM" decode bone.stm -o out.obj
expect_fail "decode --frame out of range" 1 "out.pc2" "$STM" decode bone.stm --frame 400 -o out.pc2
expect_fail "decode --threads 0" 1 "out.pc2" "$STM" decode bone.stm --threads 0 -o out.pc2
expect_fail "decode --frame not a number" 1 "out.pc2" "$STM" decode bone.stm --frame -1 -o out.pc2
expect_fail "info without input" 1 "" "$STM" info
expect_fail "compare with one input" 1 "" "$STM" compare bone.stm

# ---------------------------------------------------------------------------------
# Data and I/O errors: exit 2, nothing left behind
# ---------------------------------------------------------------------------------
expect_fail "missing input" 2 "out.stm" "$STM" encode --mesh "$BONE_OBJ" missing.pc2 -o out.stm
expect_fail "missing --mesh" 2 "out.stm" "$STM" encode --mesh missing.obj "$BONE_PC2" -o out.stm
# OBJ reading has the regular-file check and the size cap of the other readers (issue 19
# row 12): a device, a FIFO or a file above 4 GiB fails at once, naming it.
expect_fail "--mesh /dev/zero fails at once" 2 "out.stm" \
    timeout 10 "$STM" encode --mesh /dev/zero "$BONE_PC2" -o out.stm
check "the message says /dev/zero is a device" grep -q '/dev/zero is not a regular file (a character device)' stderr.txt
mkfifo fifo.obj fifo.pc2
expect_fail "--mesh a FIFO fails at once" 2 "out.stm" \
    timeout 10 "$STM" encode --mesh fifo.obj "$BONE_PC2" -o out.stm
check "the message names the FIFO" grep -q 'fifo.obj is not a regular file (a FIFO)' stderr.txt
expect_fail "a FIFO as the PC2 input fails at once" 2 "out.stm" \
    timeout 10 "$STM" encode --mesh "$BONE_OBJ" fifo.pc2 -o out.stm
check "the message names the FIFO input" grep -q 'fifo.pc2 is not a regular file (a FIFO)' stderr.txt
cp "$BONE_OBJ" huge.obj && truncate -s 4294967297 huge.obj
expect_fail "--mesh larger than 4 GiB fails at once" 2 "out.stm" \
    timeout 10 "$STM" encode --mesh huge.obj "$BONE_PC2" -o out.stm
check "the message gives the size and the limit" grep -q 'huge.obj is too large for an OBJ file: 4294967297 bytes, the limit is 4 GiB' stderr.txt
rm -f huge.obj
expect_fail "missing OBJ directory" 2 "out.stm" "$STM" encode missing_dir/ -o out.stm
expect_fail "glob matching nothing" 2 "out.stm" "$STM" encode 'objs/nothing*.obj' -o out.stm
expect_fail "unwritable output" 2 "" "$STM" encode --mesh "$BONE_OBJ" "$BONE_PC2" -o no/such/dir/out.stm

# -o equal to an input (issue 19 row 12) is refused before any work, however the path
# is spelled (the same device and inode), and nothing is written.
cp "$BONE_PC2" in.pc2 && cp "$BONE_OBJ" rest.obj && mkdir -p sub
ln -f in.pc2 hard.pc2 && ln -sf in.pc2 soft.pc2
for out in in.pc2 ./in.pc2 sub/../in.pc2 "$WORK/in.pc2" hard.pc2 soft.pc2; do
    expect_fail "encode -o $out, the input" 1 "" "$STM" encode --mesh rest.obj in.pc2 -o "$out"
    check "the message says the output is the input ($out)" grep -q "the output $out is the input in.pc2" stderr.txt
done
expect_fail "encode -o the --mesh" 1 "" "$STM" encode --mesh rest.obj in.pc2 -o ./rest.obj
check "the message says the output is the mesh" grep -q 'the output ./rest.obj is the mesh rest.obj' stderr.txt
check "the input and the mesh are untouched" bash -c "cmp -s in.pc2 '$BONE_PC2' && cmp -s rest.obj '$BONE_OBJ' && [ -L soft.pc2 ]"
rm -rf seq_in && mkdir seq_in && cp objs/frame_0000[0-3].obj seq_in/ && cp seq_in/frame_00002.obj frame2.obj
expect_fail "encode OBJ frames -o one of the frames" 1 "" "$STM" encode 'seq_in/*.obj' -o seq_in/../seq_in/frame_00002.obj
check "the message names the frame" grep -q 'is the input frame seq_in/frame_00002.obj' stderr.txt
check "the frame is untouched" cmp seq_in/frame_00002.obj frame2.obj
cp bone.stm in.stm && cp bone.stm stmdata.pc2 && ln -sf in.stm in_link.pc2
expect_fail "decode -o the input" 1 "" "$STM" decode in.stm -o ./in.stm
check "the message says the output is the input (decode)" grep -q 'decode: the output ./in.stm is the input in.stm' stderr.txt
expect_fail "decode -o a link to the input" 1 "" "$STM" decode in.stm -o in_link.pc2
expect_fail "decode --frame -o the input under another name" 1 "" "$STM" decode stmdata.pc2 --frame 2 -o "$WORK/stmdata.pc2"
check "the .stm inputs are untouched, nothing left" bash -c "cmp -s in.stm bone.stm && cmp -s stmdata.pc2 bone.stm && [ -L in_link.pc2 ] && [ -z \"\$(ls -d in.pc2.*.partial rest.obj.*.partial in.stm.*.partial in_link.pc2.*.partial stmdata.pc2.*.partial seq_in/*.partial 2>/dev/null)\" ]"

# A --mesh that is not an OBJ file (issue 19 row 12): a message naming it.
mkdir -p mesh_dir
expect_fail "--mesh a directory" 2 "out.stm" "$STM" encode --mesh mesh_dir "$BONE_PC2" -o out.stm
check "the message says the --mesh is a directory" grep -q 'encode: --mesh mesh_dir is a directory, not an OBJ file' stderr.txt
expect_fail "compare --mesh a directory" 2 "" "$STM" compare "$BONE_PC2" bone.stm --mesh mesh_dir
check "compare says the --mesh is a directory" grep -q 'compare: --mesh mesh_dir is a directory, not an OBJ file' stderr.txt
expect_fail "--mesh a PC2" 2 "out.stm" "$STM" encode --mesh "$BONE_PC2" "$BONE_PC2" -o out.stm
check "the message says the --mesh is a PC2" grep -q "$BONE_PC2 is a PC2 point cache, not an OBJ file" stderr.txt
expect_fail "--mesh a .stm" 2 "out.stm" "$STM" encode --mesh bone.stm "$BONE_PC2" -o out.stm
check "the message says the --mesh is a .stm" grep -q 'bone.stm is a .stm file, not an OBJ file' stderr.txt
printf 'hello\n' >not_a_mesh.txt
for m in bone.mdd not_a_mesh.txt; do
    expect_fail "--mesh $m" 2 "out.stm" "$STM" encode --mesh "$m" "$BONE_PC2" -o out.stm
    check "the message names $m" grep -q "^stm: error: $m" stderr.txt
done

py pc2-prefix "$BONE_PC2" short.pc2 399
py obj-edit "$BONE_OBJ" extra_vertex.obj vertex-count
expect_fail "--mesh with one vertex more than the PC2" 2 "out.stm" \
    "$STM" encode --mesh extra_vertex.obj "$BONE_PC2" -o out.stm
check "the message gives both counts" grep -q '755.*754' stderr.txt
py obj-edit "$BONE_OBJ" bad_index.obj bad-index
expect_fail "cell index out of range in --mesh" 2 "out.stm" \
    "$STM" encode --mesh bad_index.obj "$BONE_PC2" -o out.stm
py obj-edit "$BONE_OBJ" bad_number.obj bad-number
expect_fail "malformed number in --mesh" 2 "out.stm" \
    "$STM" encode --mesh bad_number.obj "$BONE_PC2" -o out.stm
py obj-edit "$BONE_OBJ" nan_mesh.obj nan
expect_fail "NaN in --mesh" 2 "out.stm" "$STM" encode --mesh nan_mesh.obj "$BONE_PC2" -o out.stm

# A UTF-8 byte order mark (issue 19 row 6): skipped at the start of a file, so the
# first 'v' line counts; elsewhere an error naming the line, never a vertex dropped.
py obj-edit "$BONE_OBJ" bom_start.obj bom-start
check "bom_start.obj starts with EF BB BF then 'v '" bash -c '[ "$(head -c 5 bom_start.obj | od -An -tx1 | tr -d " ")" = efbbbf7620 ]'
expect_ok "encode with a --mesh starting with a byte order mark" \
    "$STM" encode --mesh bom_start.obj "$BONE_PC2" -o bom.stm --quiet
check "the same file as with the unmarked mesh (every vertex, the same faces)" cmp bom.stm bone.stm
py obj-edit "$BONE_OBJ" bom_middle.obj bom-middle
expect_fail "a byte order mark in the middle of --mesh" 2 "out.stm" \
    "$STM" encode --mesh bom_middle.obj "$BONE_PC2" -o out.stm
check "the message names the line and the bytes" grep -q 'bom_middle.obj:11: unexpected bytes.*\\xEF\\xBB\\xBFv' stderr.txt
rm -rf seq_bom && mkdir seq_bom && cp objs/frame_0000[0-3].obj seq_bom/
py obj-edit objs/frame_00000.obj seq_bom/frame_00000.obj bom-start
py obj-edit objs/frame_00002.obj seq_bom/frame_00002.obj bom-start
expect_ok "encode OBJ frames whose files start with a byte order mark" "$STM" encode seq_bom -o seq_bom.stm --quiet
expect_ok "info of the OBJ frames with byte order marks" "$STM" info seq_bom.stm --json
check "the OBJ frames keep their 754 vertices" python3 -c "
import json; j = json.load(open('stdout.txt')); assert j['vertices'] == 754 and j['frames'] == 4, j"

py pc2-nan "$BONE_PC2" nan0.pc2 0 5 nan
expect_fail "NaN in the first PC2 frame" 2 "out.stm" "$STM" encode --mesh "$BONE_OBJ" nan0.pc2 -o out.stm
check "the message names frame and vertex" grep -q 'frame 0, vertex 5' stderr.txt
py pc2-nan "$BONE_PC2" nan350.pc2 350 17 inf
expect_fail "Inf in PC2 frame 350 (after segments were written)" 2 "out.stm" \
    "$STM" encode --mesh "$BONE_OBJ" nan350.pc2 -o out.stm
check "the message names frame 350, vertex 17" grep -q 'frame 350, vertex 17' stderr.txt

py pc2-patch "$BONE_PC2" badsig.pc2 sig 0
expect_fail "PC2 with a wrong signature" 2 "out.stm" "$STM" encode --mesh "$BONE_OBJ" badsig.pc2 -o out.stm
py pc2-patch "$BONE_PC2" badver.pc2 version 3
expect_fail "PC2 with version 3" 2 "out.stm" "$STM" encode --mesh "$BONE_OBJ" badver.pc2 -o out.stm
py pc2-patch "$BONE_PC2" trunc.pc2 cut 100
expect_fail "truncated PC2 data" 2 "out.stm" "$STM" encode --mesh "$BONE_OBJ" trunc.pc2 -o out.stm
py pc2-patch "$BONE_PC2" absurd.pc2 samples 2147483647
expect_fail "PC2 with an absurd sample count" 2 "out.stm" "$STM" encode --mesh "$BONE_OBJ" absurd.pc2 -o out.stm
py pc2-patch "$BONE_PC2" negpts.pc2 points -754
expect_fail "PC2 with a negative point count" 2 "out.stm" "$STM" encode --mesh "$BONE_OBJ" negpts.pc2 -o out.stm
py cut "$BONE_PC2" header_only.pc2 20
expect_fail "PC2 shorter than its header" 2 "out.stm" "$STM" encode --mesh "$BONE_OBJ" header_only.pc2 -o out.stm
py cut bone.mdd trunc.mdd 1000
expect_fail "truncated MDD" 2 "out.stm" "$STM" encode --mesh "$BONE_OBJ" trunc.mdd -o out.stm
printf 'garbage' >tiny.mdd
expect_fail "MDD shorter than its header" 2 "out.stm" "$STM" encode --mesh "$BONE_OBJ" tiny.mdd -o out.stm
printf 'hello\n' >notes.txt
expect_fail "unknown input format" 2 "out.stm" "$STM" encode --mesh "$BONE_OBJ" notes.txt -o out.stm

# OBJ frame sequences whose frames disagree.
for mode in vertex-count faces nan inf; do
    rm -rf "seq_$mode"
    mkdir "seq_$mode"
    for f in 0 1 2 3; do
        cp "objs/frame_0000$f.obj" "seq_$mode/"
    done
    py obj-edit objs/frame_00002.obj "seq_$mode/frame_00002.obj" "$mode"
    expect_fail "OBJ frames: $mode differs in frame 2" 2 "out.stm" "$STM" encode "seq_$mode" -o out.stm
    check "the message names frame_00002.obj ($mode)" grep -q 'frame_00002.obj' stderr.txt
done

# Corrupt and truncated .stm files.
py stm-flip-segment-byte bone.stm corrupt.stm
expect_fail "decode a .stm with a corrupt segment" 2 "out.pc2" "$STM" decode corrupt.stm -o out.pc2
expect_fail "decode a corrupt .stm to OBJ frames" 2 "outdir" "$STM" decode corrupt.stm -o outdir/
expect_fail "info of a .stm with a corrupt segment" 2 "" "$STM" info corrupt.stm
expect_fail "compare with a corrupt .stm" 2 "" "$STM" compare "$BONE_PC2" corrupt.stm
# A header claiming 2^30 vertices (issue 19 row 11), its CRC valid: decode and compare
# check the segments they will read (stm_decoder_segment_info) before sizing any frame
# buffer from that count, so the file is reported as corrupt, naming the segment, even
# under a memory limit where the 12.9 GB of one frame could not be had.  OpenBLAS gets
# one thread: its own pool does not start under such a limit.
py stm-set-vertices blocks.stm huge_v.stm 1073741824
expect_fail "info of a header claiming 2^30 vertices" 2 "" "$STM" info huge_v.stm
# (A sanitizer build, whose shadow memory needs terabytes of address space, cannot even
# start under such a limit: the limited runs are then skipped.)
if (ulimit -v 500000 && exec env OPENBLAS_NUM_THREADS=1 "$STM" --version) >/dev/null 2>&1; then
    for args in "decode huge_v.stm -o out.pc2" "decode huge_v.stm --frame 30 -o out.pc2" \
                "compare huge_v.stm blocks.stm" "compare blocks.stm huge_v.stm"; do
        # shellcheck disable=SC2086
        expect_fail "$args: 2^30 vertices in the header, 2 GB of address space" 2 "out.pc2" \
            env OPENBLAS_NUM_THREADS=1 bash -c 'ulimit -v 2000000 && exec "$@"' sh "$STM" $args
        # libstm refuses it at open (the first segment's chunk cannot hold 2^30
        # vertices); a codec without that bound leaves it to the segment checks.
        check "$args: corrupt, naming the segment or the count, not out of memory" \
            bash -c "grep -qE '^stm: error: huge_v.stm: (segment [0-9]*: |the header.s [0-9]* vertices cannot be coded)' stderr.txt && ! grep -q 'out of memory' stderr.txt"
    done
    # When memory is really short, the message says how much was needed: a PC2 of 100 000
    # frames (a sparse file: no disk space) compared under a 500 MB limit.
    python3 -c "import struct; open('sparse.pc2', 'wb').write(struct.pack('<12siiffi', b'POINTCACHE2\\0', 1, 754, 0.0, 1.0, 100000))"
    truncate -s $((32 + 100000 * 754 * 12)) sparse.pc2
    expect_fail "compare more frames than memory holds" 2 "" \
        env OPENBLAS_NUM_THREADS=1 bash -c 'ulimit -v 500000 && exec "$@"' sh "$STM" compare sparse.pc2 bone.stm
    check "the message says what the frames need" grep -q '^stm: error: sparse.pc2: out of memory: 100000 frames of 754 vertices need 904.8 MB$' stderr.txt
    rm -f sparse.pc2
else
    echo "skip  the runs under an address-space limit (the tool cannot start under one)"
fi

py cut bone.stm header_cut.stm 30
expect_fail "decode a .stm cut inside its header" 2 "out.pc2" "$STM" decode header_cut.stm -o out.pc2
expect_fail "info of a .stm cut inside its header" 2 "" "$STM" info header_cut.stm
expect_fail "decode a PC2 as if it were a .stm" 2 "out.pc2" "$STM" decode "$BONE_PC2" -o out.pc2
expect_fail "decode a missing .stm" 2 "out.pc2" "$STM" decode missing.stm -o out.pc2
printf '\211STM\r\n\032\n' >magic_only.stm
expect_fail "info of a .stm holding only its magic" 2 "" "$STM" info magic_only.stm

mkdir -p full_dir
echo keep >full_dir/existing.txt
expect_fail "decode into a non-empty directory" 2 "" "$STM" decode bone.stm -o full_dir/
check "the non-empty directory is untouched" bash -c '[ "$(ls full_dir)" = existing.txt ] && [ -z "$(ls -d full_dir.*.partial full_dir.partial* 2>/dev/null)" ]'
expect_fail "decode into a missing parent directory" 2 "" "$STM" decode bone.stm -o no/such/out.pc2

expect_fail "compare with different frame counts" 2 "" "$STM" compare "$BONE_PC2" short.pc2
expect_fail "compare with a missing file" 2 "" "$STM" compare "$BONE_PC2" missing.pc2
expect_fail "compare with a --mesh of another vertex count" 2 "" \
    "$STM" compare "$BONE_PC2" bone.stm --mesh extra_vertex.obj

# Bad encoder input (docs/robustness.md): each encodes within the bound
# KG <= 100 sqrt(1 - 0.999) = 3.17 % (fixed blocks, --mode fixed) or fails with status 2.
for kind in one-vertex one-frame three-frames isolated two-components degenerate duplicated; do
    py synth "$kind" "synth_$kind.obj" "synth_$kind.pc2"
    expect_ok "encode input with $kind" "$STM" encode --mesh "synth_$kind.obj" "synth_$kind.pc2" \
        -o "synth_$kind.stm" --mode fixed --omega 0.999 --block 5
    expect_ok "compare input with $kind" "$STM" compare "synth_$kind.pc2" "synth_$kind.stm" --json
    check "input with $kind round-trips within the bound" py roundtrip-json stdout.txt 3.17
done
py synth zero-vertices synth_zero.obj synth_zero.pc2
expect_fail "encode input with zero vertices" 2 "out.stm" \
    "$STM" encode --mesh synth_zero.obj synth_zero.pc2 -o out.stm --mode fixed
py synth degenerate synth_bad.obj synth_bad.pc2
py obj-edit synth_bad.obj synth_bad_index.obj bad-index
expect_fail "encode a mesh whose cell index is past the vertices" 2 "out.stm" \
    "$STM" encode --mesh synth_bad_index.obj synth_bad.pc2 -o out.stm --mode fixed
py pc2-nan synth_bad.pc2 synth_inf.pc2 2 3 -inf
expect_fail "encode a PC2 holding -inf" 2 "out.stm" \
    "$STM" encode --mesh synth_bad.obj synth_inf.pc2 -o out.stm --mode fixed

# The golden files of tests/data/: the bad ones fail with status 2, leaving nothing.
if [ -n "$GOLDEN" ]; then
    while read -r file open_status read_status frames truncated source max_kg; do
        case $file in ''|'#'*) continue ;; esac
        if [ "$open_status" != OK ]; then
            expect_fail "info of golden $file" 2 "" "$STM" info "$GOLDEN/$file"
            expect_fail "decode of golden $file" 2 "out.pc2" "$STM" decode "$GOLDEN/$file" -o out.pc2
        elif [ "$read_status" != OK ] && [ "$frames" -gt 0 ]; then
            expect_fail "decode of golden $file" 2 "out.pc2" "$STM" decode "$GOLDEN/$file" -o out.pc2
        elif [ "$frames" -gt 0 ]; then
            expect_ok "decode of golden $file" "$STM" decode "$GOLDEN/$file" -o "golden_$file.pc2"
            check "golden $file gives $frames frames" bash -c \
                "python3 '$WORK/helper.py' pc2-header 'golden_$file.pc2' | grep -q ' $frames\$'"
        fi
    done <"$GOLDEN/expected.txt"
fi

# Arrays (format 1.3): listed by info, named when decode cannot write them.
if [ -n "$GOLDEN" ]; then
    expect_ok "info of a file with arrays" "$STM" info "$GOLDEN/good-wave-arrays.stm"
    check "info lists the arrays with their bounds" bash -c \
        "grep -E -q '^  temperature +point float64 +1 varies +0.001 ' stdout.txt &&
         grep -E -q '^  material +cell +int32 +1 static +exact ' stdout.txt"
    expect_ok "info --json of a file with arrays" "$STM" info --json "$GOLDEN/good-wave-arrays.stm"
    check "info --json gives the arrays" python3 -c "
import json; d = json.load(open('stdout.txt'))
a = {x['name']: x for x in d['arrays']}
assert set(a) == {'temperature', 'velocity', 'flag', 'material'}, a
assert a['temperature']['bound'] == 0.001 and a['temperature']['max_error'] <= 0.001
assert a['material']['static'] and a['material']['association'] == 'cell'
assert d['array_bytes'] == sum(x['bytes'] for x in d['arrays'])"
    expect_ok "decode of a file with arrays" "$STM" decode "$GOLDEN/good-wave-arrays.stm" -o arrays.pc2
    check "decode names the arrays it cannot write" grep -q \
        "holds 4 point/cell arrays (temperature, velocity, flag, material)" stderr.txt
fi

echo
echo "$PASS passed, $FAIL failed"
[ "$FAIL" -eq 0 ]
