"""Point and cell arrays (format 1.3, issue 15) through pystm: every dtype round trips
bit for bit when stored exactly, point and cell data, static and time-varying, in
pystm.encode, encode_file and the streaming Encoder; a bounded float array is within
its bound on every value (measured here, independently of libstm's record, which is
checked against the measure); refusals name the array; the CalculiX beam of
../shared/data/fields/beam (read without ParaView, from its .vtu files) comes back
exactly, and within 1e-3 and 1e-5 of each array's range when bounded."""

from __future__ import annotations

import io
import pickle
import struct
import xml.etree.ElementTree as ET
import zlib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pystm
from conftest import DATA_DIR

DTYPES = [np.int8, np.uint8, np.int16, np.uint16, np.int32, np.uint32, np.int64,
          np.uint64, np.float32, np.float64]


def _mesh(F: int = 6, n: int = 5) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A small moving quad grid: frames [F, V, 3] float32, its quads [C, 4]."""
    x, y = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    frames = [np.stack([x, y, 0.1 * np.sin(x * 3 + 0.3 * f) * y], -1).reshape(-1, 3)
              for f in range(F)]
    quads = [(i * n + j, i * n + j + 1, (i + 1) * n + j + 1, (i + 1) * n + j)
             for i in range(n - 1) for j in range(n - 1)]
    return np.asarray(frames, np.float32), np.asarray(quads, np.int64), np.arange(F) * 0.5


def _random(dtype: Any, shape: tuple[int, ...], rng: np.random.Generator) -> np.ndarray:
    dt = np.dtype(dtype)
    if dt.kind == "f":
        return (rng.standard_normal(shape) * 100).astype(dt)
    info = np.iinfo(dt)
    # The whole range of the type, its ends included.
    a = rng.integers(info.min, info.max, size=shape, dtype=dt, endpoint=True)
    a.flat[0], a.flat[-1] = info.min, info.max
    return a


@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: np.dtype(d).name)
def test_every_dtype_round_trips_exactly(dtype: Any) -> None:
    verts, quads, times = _mesh()
    F, V = verts.shape[:2]
    C = len(quads)
    rng = np.random.default_rng(7)
    pv = _random(dtype, (F, V, 3), rng)
    ps = _random(dtype, (V,), rng)
    cv = _random(dtype, (F, C), rng)
    cs = _random(dtype, (C, 2), rng)
    data = pystm.encode(verts, quads, times,
                        point_data={"pv": pv, "ps": pystm.static(ps)},
                        cell_data={"cv": cv, "cs": pystm.static(cs)})
    r = pystm.open(data)
    # Quads: no CONN encoding 4 (triangles only) and exact arrays only (no residual
    # model 1), so format 1.6, two below the newest (1.8).
    assert r.format_version == (1, 6) and pystm.FORMAT_VERSION == (1, 8)
    assert list(r.point_data) == ["pv", "ps"] and list(r.cell_data) == ["cv", "cs"]
    for acc, want, static, comps in ((r.point_data["pv"], pv, False, 3),
                                     (r.point_data["ps"], ps, True, 1),
                                     (r.cell_data["cv"], cv, False, 1),
                                     (r.cell_data["cs"], cs, True, 2)):
        assert acc.dtype == np.dtype(dtype) and acc.components == comps
        assert acc.static is static and acc.bound == 0 and acc.declared_bound.exact
        got = acc[:]
        assert got.dtype == np.dtype(dtype)
        full = np.broadcast_to(want, (F,) + want.shape) if static else want
        # Bit for bit (NaN-free values; array_equal on the bytes).
        assert got.shape == full.shape and got.tobytes() == np.ascontiguousarray(full).tobytes()
        assert acc[2].tobytes() == np.ascontiguousarray(full[2]).tobytes()
        assert acc.stats.max_error == 0 and acc.stats.bound == 0
    # What encode returns lists every array, in declaration order, with its bytes.
    assert [(a.association, a.name) for a in data.arrays] == [
        ("point", "pv"), ("point", "ps"), ("cell", "cv"), ("cell", "cs")]
    assert all(a.bytes > 0 and a.exact and a.dtype == np.dtype(dtype).name for a in data.arrays)
    assert data.arrays == r.array_stats
    assert [a.num_values for a in data.arrays] == [F * V * 3, V, F * C, 2 * C]


def test_special_float_values_exact() -> None:
    verts, quads, times = _mesh(F=3)
    V = verts.shape[1]
    vals = np.zeros((3, V), np.float64)
    vals[0, :6] = [np.nan, np.inf, -np.inf, -0.0, 5e-324, np.finfo(np.float64).max]
    vals[1] = np.linspace(-1, 1, V)
    vals[2] = np.float64(np.pi)
    r = pystm.open(pystm.encode(verts, quads, times, point_data={"x": vals}))
    assert r.point_data["x"][:].tobytes() == vals.tobytes()  # NaN bits, -0.0 included


def _indep_range(a: np.ndarray) -> float:
    f = a[np.isfinite(a)].astype(np.float64)
    return float(f.max() - f.min())


@pytest.mark.parametrize("dtype", [np.float32, np.float64], ids=["float32", "float64"])
@pytest.mark.parametrize("rel", [1e-3, 1e-5])
def test_relative_bound_holds_on_every_value(dtype: Any, rel: float) -> None:
    verts, quads, times = _mesh(F=10, n=9)
    F, V = verts.shape[:2]
    t = np.arange(F)[:, None, None]
    base = verts.astype(np.float64)
    # A smooth field plus noise: something a codec can gain on and must not overstep.
    field = (np.sin(3 * base + 0.2 * t) * 50 + 20 +
             np.random.default_rng(1).standard_normal((F, V, 3))).astype(dtype)
    data = pystm.encode(verts, quads, times, point_data={"f": field},
                        bounds={"f": ("rel", rel)})
    r = pystm.open(data)
    acc = r.point_data["f"]
    got = acc[:]
    assert got.dtype == np.dtype(dtype) and got.shape == field.shape
    rng = _indep_range(field)
    err = np.abs(got.astype(np.float64) - field.astype(np.float64))
    assert err.max() <= rel * rng, (err.max(), rel * rng)
    # The declaration: relative to the whole series' range, as pystm measured it.
    d = acc.declared_bound
    assert d.max_error == 0 and d.max_error_rel == rel
    assert d.reference_range == pytest.approx(rng, rel=1e-12)
    st = acc.stats
    assert 0 < st.bound <= rel * rng * (1 + 1e-12)
    # libstm's record is the measure: within the bound, and equal to what is seen.
    assert err.max() <= st.max_error * (1 + 1e-9) + 1e-300
    assert st.max_error == pytest.approx(err.max(), rel=1e-6, abs=1e-12 * rng)
    assert st.rms_error == pytest.approx(float(np.sqrt(np.mean(err ** 2))), rel=1e-4)
    assert not st.missed and data.stats.ok
    # A bound is worth something: fewer bytes than exact storage of the same values.
    exact = pystm.encode(verts, quads, times, point_data={"f": field}).arrays[0]
    assert st.bytes < exact.bytes


def test_absolute_bound_and_cell_data_bound() -> None:
    verts, quads, times = _mesh(F=8, n=7)
    F, C = verts.shape[0], len(quads)
    vm = (np.random.default_rng(3).random((F, C)) * 1000).astype(np.float64)
    data = pystm.encode(verts, quads, times, cell_data={"von_mises": vm},
                        bounds={"von_mises": 0.25})
    acc = pystm.open(data).cell_data["von_mises"]
    err = np.abs(acc[:] - vm)
    assert err.max() <= 0.25
    assert acc.declared_bound == pystm.ArrayBound(0.25, 0.0, 0.0)
    assert 0 < acc.bound <= 0.25 and acc.stats.max_error == pytest.approx(err.max(), rel=1e-6)
    assert "von_mises" in data.arrays[0].describe() and "bound" in data.arrays[0].describe()


def test_point_and_cell_arrays_of_one_name() -> None:
    verts, quads, times = _mesh(F=4)
    F, V, C = verts.shape[0], verts.shape[1], len(quads)
    p = np.ones((F, V), np.float32)
    c = np.full((F, C), 2.0, np.float32)
    with pytest.raises(pystm.InvalidArgumentError, match=r"both point_data and cell_data"):
        pystm.encode(verts, quads, point_data={"T": p}, cell_data={"T": c},
                     bounds={"T": 0.1})
    data = pystm.encode(verts, quads, point_data={"T": p}, cell_data={"T": c},
                        bounds={("cell", "T"): 0.1})
    r = pystm.open(data)
    assert r.point_data["T"].bound == 0 and r.cell_data["T"].declared_bound.max_error == 0.1
    assert np.array_equal(r.point_data["T"][1], p[1])


def test_indexing_like_the_reader() -> None:
    verts, quads, times = _mesh(F=9)
    F, V = verts.shape[:2]
    u = np.arange(F * V * 3, dtype=np.int32).reshape(F, V, 3)
    s = np.arange(V, dtype=np.uint16)
    r = pystm.open(pystm.encode(verts, quads, times,
                                point_data={"u": u, "s": pystm.static(s)}))
    a = r.point_data["u"]
    assert len(a) == F and a.shape == (V, 3) and r.point_data["s"].shape == (V,)
    assert np.array_equal(a[-1], u[-1]) and np.array_equal(a[2:7:2], u[2:7:2])
    assert np.array_equal(a[[5, 1, 5]], u[[5, 1, 5]])
    mask = np.arange(F) % 3 == 0
    assert np.array_equal(a[mask], u[mask])
    assert np.array_equal(a[np.array([[0, 1], [2, 3]])], u[np.array([[0, 1], [2, 3]])])
    assert a[4:4].shape == (0, V, 3) and np.array_equal(a.read(3, 2), u[3:5])
    assert [np.array_equal(x, y) for x, y in zip(a, u)] == [True] * F
    assert np.array_equal(r.point_data["s"].values, s)
    assert np.array_equal(r.point_data["s"][7], s)
    with pytest.raises(IndexError):
        a[F]
    with pytest.raises(TypeError):
        a[0, 1]
    with pytest.raises(ValueError, match="time-varying"):
        a.values
    with pytest.raises(KeyError, match="the arrays are: u, s"):
        r.point_data["nope"]
    assert len(r.cell_data) == 0 and [x.name for x in r.arrays] == ["u", "s"]
    r.close()
    with pytest.raises(pystm.BadStateError):
        a[0]


def test_streaming_encoder_matches_encode(tmp_path: Path) -> None:
    verts, quads, times = _mesh(F=10)
    F, V = verts.shape[:2]
    C = len(quads)
    rng = np.random.default_rng(5)
    vel = rng.standard_normal((F, V, 3))
    mat = rng.integers(0, 5, C).astype(np.int8)
    gid = np.arange(V, dtype=np.int64)
    temp = rng.random((F, C)).astype(np.float32)
    bounds = {"vel": ("rel", 1e-4, _indep_range(vel))}
    one = pystm.encode(verts, quads, times, point_data={"vel": vel, "gid": pystm.static(gid)},
                       cell_data={"mat": pystm.static(mat), "temp": temp}, bounds=bounds)
    out = io.BytesIO()
    with pystm.Encoder(out, quads, V,
                       point_data={"vel": pystm.ArraySpec(np.float64, 3),
                                   "gid": pystm.static(gid)},
                       cell_data={"mat": pystm.static(mat),
                                  "temp": pystm.ArraySpec("float32")},
                       bounds=bounds) as enc:
        for a, b in ((0, 3), (3, 4), (4, 10)):
            enc.push(verts[a:b], times[a:b], point_data={"vel": vel[a:b]},
                     cell_data={"temp": temp[a:b]})
    # Batches of any size give the bytes of one-shot encoding, arrays included.
    assert out.getvalue() == bytes(one)
    assert enc.array_stats == one.arrays
    # One frame at a time, each array as one frame's values ([N, C] / [N]).
    path = tmp_path / "one.stm"
    with pystm.Encoder(path, quads, point_data={"vel": pystm.ArraySpec(np.float64, 3),
                                                "gid": pystm.static(gid)},
                       cell_data={"mat": pystm.static(mat), "temp": pystm.ArraySpec(np.float32)},
                       bounds=bounds) as enc:
        for f in range(F):
            enc.push(verts[f], times[f:f + 1], point_data={"vel": vel[f]},
                     cell_data={"temp": temp[f]})
    assert path.read_bytes() == bytes(one)
    r = pystm.open(path)
    assert np.array_equal(r.cell_data["mat"].values, mat)
    assert np.array_equal(r.cell_data["temp"][:], temp)
    assert np.array_equal(r.point_data["gid"][3], gid)
    assert np.abs(r.point_data["vel"][:] - vel).max() <= 1e-4 * _indep_range(vel)
    # encode_file writes the same file.
    p2 = tmp_path / "two.stm"
    pystm.encode_file(p2, verts, quads, times,
                      point_data={"vel": vel, "gid": pystm.static(gid)},
                      cell_data={"mat": pystm.static(mat), "temp": temp}, bounds=bounds)
    assert p2.read_bytes() == bytes(one)
    # Encoded keeps its arrays through pickle.
    back = pickle.loads(pickle.dumps(one))
    assert back.arrays == one.arrays and bytes(back) == bytes(one)


def test_streaming_refusals() -> None:
    verts, quads, times = _mesh(F=4)
    V = verts.shape[1]
    decl = {"vel": pystm.ArraySpec(np.float64, 3)}
    enc = pystm.Encoder(io.BytesIO(), quads, V, point_data=decl)
    with pytest.raises(pystm.InvalidArgumentError, match=r"point_data\['vel'\] is time-varying"):
        enc.push(verts[:2])
    with pytest.raises(TypeError, match=r"point_data\['vel'\].*float32.*float64"):
        enc.push(verts[:2], point_data={"vel": np.zeros((2, V, 3), np.float32)})
    with pytest.raises(pystm.InvalidArgumentError, match=r"point_data\['vel'\]: 2 components"):
        enc.push(verts[:2], point_data={"vel": np.zeros((2, V, 2))})
    with pytest.raises(pystm.InvalidArgumentError, match=r"point_data\['vel'\].*\[3, 25, C\]"):
        enc.push(verts[:3], point_data={"vel": np.zeros((2, V, 3))})
    with pytest.raises(pystm.InvalidArgumentError, match=r"point_data\['other'\] not declared"):
        enc.push(verts[:2], point_data={"vel": np.zeros((2, V, 3)),
                                        "other": np.zeros((2, V))})
    # Nothing was kept by the refused pushes: the stream goes on.
    enc.push(verts, point_data={"vel": np.zeros((4, V, 3))})
    assert enc.frames_pushed == 4
    enc.finish()
    with pytest.raises(TypeError, match=r"point_data\['x'\].*ArraySpec"):
        pystm.Encoder(io.BytesIO(), quads, V, point_data={"x": np.zeros((4, V))})
    with pytest.raises(TypeError, match=r"point_data\['x'\].*bool"):
        pystm.Encoder(io.BytesIO(), quads, V, point_data={"x": pystm.ArraySpec(np.bool_)})
    with pytest.raises(pystm.InvalidArgumentError, match=r"point_data\['s'\].*static.*\[25, C\]"):
        pystm.Encoder(io.BytesIO(), quads, V, point_data={"s": pystm.static(np.zeros(V + 1))})
    enc = pystm.Encoder(io.BytesIO(), quads, V, point_data={"s": pystm.static(np.zeros(V))})
    with pytest.raises(pystm.InvalidArgumentError, match=r"point_data\['s'\] is static"):
        enc.push(verts, point_data={"s": np.zeros((4, V))})
    enc.close()


@pytest.mark.parametrize("bad, match", [
    (np.zeros((6, 25), bool), r"point_data\['a'\]: dtype bool"),
    (np.zeros((6, 25), np.complex64), r"point_data\['a'\]: dtype complex64"),
    (np.zeros((6, 25), np.float16), r"point_data\['a'\]: dtype float16"),
    (np.array([["x"] * 25] * 6), r"point_data\['a'\]: dtype <U1"),
    (np.zeros((6, 25), object), r"point_data\['a'\]: dtype object"),
])
def test_bad_dtypes_are_refused_by_name(bad: np.ndarray, match: str) -> None:
    verts, quads, times = _mesh()
    with pytest.raises(TypeError, match=match):
        pystm.encode(verts, quads, point_data={"a": bad})


def test_bad_shapes_and_names_are_refused_by_name() -> None:
    verts, quads, times = _mesh()
    F, V, C = verts.shape[0], verts.shape[1], len(quads)
    cases: list[tuple[dict[str, Any], str]] = [
        (dict(point_data={"u": np.zeros((F, V + 1, 3))}), r"point_data\['u'\].*\[6, 25, C\]"),
        (dict(point_data={"u": np.zeros((F - 1, V, 3))}), r"point_data\['u'\].*got \[5, 25, 3\]"),
        (dict(point_data={"u": np.zeros((F, V, 10))}), r"point_data\['u'\]: 10 components"),
        (dict(point_data={"u": np.zeros((V, 3))}), r"point_data\['u'\].*pystm.static"),
        (dict(point_data={"u": np.zeros(V)}), r"point_data\['u'\].*time-varying"),
        (dict(cell_data={"c": np.zeros((F, V))}), r"cell_data\['c'\].*\[6, 16, C\].*per cell"),
        (dict(cell_data={"c": pystm.static(np.zeros((C + 1, 2)))}), r"cell_data\['c'\].*static"),
        (dict(point_data=[("d", np.zeros((F, V))), ("d", np.zeros((F, V)))]),
         r"point_data: the array name 'd' is given twice"),
        (dict(point_data={"": np.zeros((F, V))}), r"point_data\[''\].*1 to 255 bytes"),
        (dict(point_data={"x" * 256: np.zeros((F, V))}), r"1 to 255 bytes"),
        (dict(point_data={"a\0b": np.zeros((F, V))}), r"zero byte"),
        (dict(point_data={"u": np.zeros((F, V))}, bounds={"v": 0.1}),
         r"bounds names 'v', which is not among the arrays \(point_data\['u'\]\)"),
        (dict(point_data={"i": np.zeros((F, V), np.int32)}, bounds={"i": 0.1}),
         r"point_data\['i'\].*int32.*exactly"),
        (dict(point_data={"u": np.zeros((F, V))}, bounds={"u": -1.0}),
         r"bounds for point_data\['u'\]: -1.0"),
        (dict(point_data={"u": np.zeros((F, V))}, bounds={"u": ("rel", 2.0)}),
         r"point_data\['u'\].*at most 1"),
        (dict(point_data={"u": np.zeros((F, V))}, bounds={"u": ("pct", 1.0)}),
         r"point_data\['u'\].*expected a number"),
        (dict(point_data={"u": np.zeros((F, V))}, bounds={"u": float("nan")}),
         r"point_data\['u'\].*not a finite"),
    ]
    for kwargs, match in cases:
        with pytest.raises(pystm.InvalidArgumentError, match=match):
            pystm.encode(verts, quads, times, **kwargs)
    with pytest.raises(pystm.InvalidArgumentError, match=r"cell_data\['c'\]: cell data on a mesh without cells"):
        pystm.encode(verts, None, cell_data={"c": np.zeros((F, 1))})
    with pytest.raises(TypeError, match=r"array names must be str"):
        pystm.encode(verts, quads, point_data={1: np.zeros((F, V))})
    # An [F, N] array where F == N is read as [F, N] (time-varying), never guessed as
    # static [N, C]: the static reading needs pystm.static.
    sq_verts = np.repeat(verts[:1], V, axis=0) + np.arange(V, dtype=np.float32)[:, None, None]
    sq = np.arange(V * V, dtype=np.float32).reshape(V, V)
    r = pystm.open(pystm.encode(sq_verts, quads, point_data={"sq": sq}))
    assert not r.point_data["sq"].static and np.array_equal(r.point_data["sq"][3], sq[3])


def test_bound_on_a_static_array_holds() -> None:
    verts, quads, times = _mesh()
    V = verts.shape[1]
    s = np.random.default_rng(2).random(V) * 100
    data = pystm.encode(verts, quads, point_data={"s": pystm.static(s)},
                        bounds={"s": ("rel", 1e-2)})
    acc = pystm.open(data).point_data["s"]
    err = np.abs(acc.values - s).max()
    assert acc.static and err <= 1e-2 * _indep_range(s)
    assert data.arrays[0].max_error == pytest.approx(err, rel=1e-9, abs=1e-300)
    # Any byte order in, native out, values kept.
    be = np.random.default_rng(4).random((verts.shape[0], V)).astype(">f8")
    r = pystm.open(pystm.encode(verts, quads, point_data={"b": be}))
    assert r.point_data["b"].dtype == np.float64 and np.array_equal(r.point_data["b"][:], be)


def test_relative_bound_on_a_constant_array() -> None:
    # The range is 0, so is the bound: the values come back exactly.
    verts, quads, times = _mesh(F=3)
    V = verts.shape[1]
    const = np.full((3, V), 7.5)
    r = pystm.open(pystm.encode(verts, quads, point_data={"k": const},
                                bounds={"k": ("rel", 1e-3)}))
    assert np.array_equal(r.point_data["k"][:], const)
    assert r.point_data["k"].declared_bound.reference_range == 0


# -- the CalculiX beam, read without ParaView ----------------------------------------

def _vtu(path: Path) -> tuple[ET.Element, bytes]:
    """The XML of a .vtu of the beam and its appended data (raw binary, zlib blocks,
    UInt64 headers, as its README says): a small reader of that layout only."""
    raw = path.read_bytes()
    start = raw.index(b"<AppendedData")
    root = ET.fromstring(raw[:start].decode() + "</VTKFile>")
    assert root.get("compressor") == "vtkZLibDataCompressor"
    assert root.get("header_type") == "UInt64"
    return root, raw[raw.index(b"_", start) + 1:]


_VTK_TYPES = {"Float64": np.float64, "Float32": np.float32, "Int64": np.int64,
              "Int32": np.int32, "UInt8": np.uint8}


def _data_array(da: ET.Element, blob: bytes) -> np.ndarray:
    offset = int(da.get("offset", "0"))
    nb = struct.unpack_from("<Q", blob, offset)[0]
    sizes = struct.unpack_from("<%dQ" % (3 + nb), blob, offset)
    pos, data = offset + 8 * (3 + nb), b""
    for c in sizes[3:]:
        data += zlib.decompress(blob[pos:pos + c])
        pos += c
    vals = np.frombuffer(data, _VTK_TYPES[da.get("type", "Float64")])
    c = int(da.get("NumberOfComponents", "1"))
    return vals.reshape(-1, c) if c > 1 else vals


def _vtu_arrays(path: Path) -> dict[str, np.ndarray]:
    """Points (as "__points__") and point arrays of one .vtu of the beam."""
    root, blob = _vtu(path)
    out = {"__points__": _data_array(next(root.iter("Points")).find("DataArray"), blob)}  # type: ignore[arg-type]
    for da in next(root.iter("PointData")).findall("DataArray"):
        out[da.get("Name", "")] = _data_array(da, blob)
    return out


def _beam_cells(path: Path) -> pystm.Cells:
    root, blob = _vtu(path)
    got = {da.get("Name", ""): _data_array(da, blob)
           for da in next(root.iter("Cells")).findall("DataArray")}
    offsets = np.concatenate([[0], got["offsets"]]).astype(np.uint32)
    return pystm.Cells(got["types"].astype(np.uint8), offsets,
                       got["connectivity"].astype(np.uint32))


@pytest.fixture(scope="module")
def beam() -> dict[str, Any]:
    pvd = DATA_DIR / "fields" / "beam" / "beam.pvd"
    if not pvd.is_file():
        pytest.skip(f"shared data set fields/beam not found under {DATA_DIR}")
    steps = [(float(d.get("timestep", "0")), pvd.parent / d.get("file", ""))
             for d in ET.parse(pvd).getroot().iter("DataSet")]
    frames = [_vtu_arrays(p) for _, p in steps]
    names = [n for n in frames[0] if n != "__points__"]
    return {"times": np.array([t for t, _ in steps]),
            "points": np.stack([f["__points__"] for f in frames]),
            "arrays": {n: np.stack([f[n] for f in frames]) for n in names},
            "cells": _beam_cells(steps[0][1])}


def test_beam_exact(beam: dict[str, Any]) -> None:
    arrays = beam["arrays"]
    assert set(arrays) == {"U", "VELO", "S", "E", "RF", "ERROR"}
    data = pystm.encode(beam["points"], beam["cells"], beam["times"], point_data=arrays)
    r = pystm.open(data)
    assert r.format_version == (1, 6) and r.dtype == np.float64
    for name, want in arrays.items():
        got = r.point_data[name][:]
        assert got.dtype == np.float64 and got.tobytes() == want.tobytes(), name
    raw = sum(a.nbytes for a in arrays.values())
    stored = sum(a.bytes for a in data.arrays)
    # Exact storage of 6-significant-digit solver output: smaller than the raw doubles.
    assert 0 < stored < raw


@pytest.mark.parametrize("rel", [1e-3, 1e-5])
def test_beam_bounded(beam: dict[str, Any], rel: float) -> None:
    arrays = beam["arrays"]
    bounds = {n: ("rel", rel) for n in arrays}
    data = pystm.encode(beam["points"], beam["cells"], beam["times"], point_data=arrays,
                        bounds=bounds)
    r = pystm.open(data)
    for name, want in arrays.items():
        acc = r.point_data[name]
        rng = _indep_range(want)
        err = np.abs(acc[:] - want)
        assert err.max() <= rel * rng, (name, err.max(), rel * rng)
        assert acc.declared_bound.reference_range == pytest.approx(rng, rel=1e-12)
        assert acc.stats.max_error == pytest.approx(err.max(), rel=1e-6, abs=1e-9 * rng)
    exact = pystm.encode(beam["points"], beam["cells"], beam["times"], point_data=arrays)
    assert sum(a.bytes for a in data.arrays) < sum(a.bytes for a in exact.arrays)


def _segment_rms(r: pystm.Reader, name: str, want: np.ndarray) -> list[float]:
    """The RMS error of each segment of point array `name`, measured here."""
    got = r.point_data[name][:].astype(np.float64)
    err = got - want.astype(np.float64)
    return [float(np.sqrt(np.mean(err[s.first_frame:s.first_frame + s.num_frames] ** 2)))
            for s in r.segments]


@pytest.mark.parametrize("rel", [1e-3, 1e-4])
def test_rms_target_holds_on_every_segment(rel: float) -> None:
    verts, quads, times = _mesh(F=24, n=12)
    F, V = verts.shape[:2]
    t = np.arange(F)[:, None, None]
    rng = np.random.default_rng(3)
    smooth = np.sin(3 * verts.astype(np.float64) + 0.2 * t) * 50
    noisy = rng.standard_normal((F, V, 2)) * 10
    arrays = {"smooth": smooth, "noisy": noisy.astype(np.float32)}
    data = pystm.encode(verts, quads, times, point_data=arrays, block_frames=8, mode="fixed",
                        target_motion=0,
                        bounds={"smooth": ("rms_rel", rel), "noisy": ("rms_rel", rel)})
    r = pystm.open(data)
    assert len(r.segments) == 3
    enc = {a.name: a for a in data.arrays}
    for name, want in arrays.items():
        target = rel * _indep_range(want)
        per_segment = _segment_rms(r, name, want)
        assert max(per_segment) <= target, (name, per_segment, target)
        err = r.point_data[name][:].astype(np.float64) - want.astype(np.float64)
        whole = float(np.sqrt(np.mean(err ** 2)))
        st = enc[name]
        # The encoder's record is the measure, and the target is not overshot by much:
        # a coarser grid would have missed it.
        assert st.rms_error == pytest.approx(whole, rel=1e-6)
        assert 0.7 * target <= whole <= target
        assert st.rms_target == pystm.ArrayRmsTarget(0.0, rel, pytest.approx(
            _indep_range(want), rel=1e-12))
        assert st.declared.exact and not st.exact and not st.missed
        assert "target" in st.describe()
        # Not recorded in the file: the reader sees the bound coded with and the errors.
        rs = r.point_data[name].stats
        assert rs.rms_target.none and rs.bound == st.bound
        assert rs.rms_error == pytest.approx(whole, rel=1e-6)
        assert "chosen for an RMS target" in rs.describe()
    assert data.stats.ok


def test_rms_target_with_a_bound_and_streaming(tmp_path: Path) -> None:
    verts, quads, times = _mesh(F=12, n=10)
    F, V = verts.shape[:2]
    field = np.random.default_rng(5).uniform(-1, 1, (F, V)) * 100
    # Both hold: every value within the bound, every segment's RMS within the target.
    data = pystm.encode(verts, quads, times, point_data={"f": field}, block_frames=6,
                        mode="fixed", target_motion=0, bounds={"f": [("abs", 0.5), ("rms", 0.1)]})
    r = pystm.open(data)
    err = np.abs(r.point_data["f"][:] - field)
    assert err.max() <= 0.5
    assert max(_segment_rms(r, "f", field)) <= 0.1
    st = data.arrays[0]
    assert st.declared == pystm.ArrayBound(0.5, 0.0, 0.0)
    assert st.rms_target == pystm.ArrayRmsTarget(0.1, 0.0, 0.0)
    assert st.bound < 0.5  # the target decided
    # The streaming Encoder: a relative target against a declared range, batch by batch,
    # gives the bytes of pystm.encode.
    rng_f = _indep_range(field)
    bounds = {"f": ("rms_rel", 1e-3, rng_f)}
    one = pystm.encode(verts, quads, times, point_data={"f": field}, bounds=bounds)
    path = tmp_path / "s.stm"
    with pystm.Encoder(path, quads, point_data={"f": pystm.ArraySpec(np.float64)},
                       bounds=bounds) as enc:
        for k in range(0, F, 5):
            enc.push(verts[k:k + 5], times[k:k + 5], point_data={"f": field[k:k + 5]})
    assert path.read_bytes() == bytes(one)
    assert enc.array_stats[0].rms_target == pystm.ArrayRmsTarget(0.0, 1e-3, rng_f)
    assert enc.array_stats[0].rms_error <= 1e-3 * rng_f


@pytest.mark.parametrize("spec, match", [
    (("rms", -1.0), "not a finite"),
    (("rms_rel", 2.0), "at most 1"),
    (("rms_rel", float("nan")), "not a finite"),
    ([("rel", 1e-3), ("abs", 1.0)], "one bound and one RMS target"),
    ([("rms", 1.0), ("rms_rel", 1e-3)], "one bound and one RMS target"),
    ([], "one bound and one RMS target"),
    (("rmsx", 1.0), "an RMS target"),
])
def test_rms_target_refusals(spec: Any, match: str) -> None:
    verts, quads, times = _mesh()
    f = np.zeros(verts.shape[:2])
    with pytest.raises(pystm.InvalidArgumentError, match=match):
        pystm.encode(verts, quads, times, point_data={"f": f}, bounds={"f": spec})
    ids = np.zeros(verts.shape[:2], np.int32)
    with pytest.raises(pystm.InvalidArgumentError, match="stored exactly"):
        pystm.encode(verts, quads, times, point_data={"i": ids}, bounds={"i": ("rms", 1.0)})


@pytest.mark.parametrize("rel", [1e-3, 1e-4])
def test_beam_rms_target(beam: dict[str, Any], rel: float) -> None:
    arrays = beam["arrays"]
    data = pystm.encode(beam["points"], beam["cells"], beam["times"], point_data=arrays,
                        bounds={n: ("rms_rel", rel) for n in arrays})
    r = pystm.open(data)
    for name, want in arrays.items():
        target = rel * _indep_range(want)
        per_segment = _segment_rms(r, name, want)
        assert max(per_segment) <= target, (name, per_segment, target)
        assert r.point_data[name].stats.bound > 0
    assert data.stats.ok
