"""The compressors compared by bench_peers.py, each as a codec with a parameter sweep.

Every codec turns an animation (float32 array [F, V, 3], triangles [T, 3]) into bytes
and back into an array of the same shape; the benchmark measures only what comes out
of decode, never a codec's own claims.  Each `sweep()` yields (label, params) pairs
from coarse to fine.  The byte count of a codec is everything needed to decode the
positions; the connectivity is left out for every codec (libstm's CONN chunk is
subtracted and reported separately), so the rates compare positions with positions.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np


class Codec:
    """A compressor under test: a name, a family, a sweep, encode and decode."""

    name = "?"
    family = "?"

    def sweep(self, frames: np.ndarray):
        raise NotImplementedError

    def encode(self, frames: np.ndarray, faces: np.ndarray, **params) -> bytes:
        raise NotImplementedError

    def decode(self, blob: bytes, shape, faces: np.ndarray, **params) -> np.ndarray:
        raise NotImplementedError

    def position_bytes(self, blob: bytes) -> int:
        """Bytes that count for the rate (all of them unless a codec says otherwise)."""
        return len(blob)


def bbox_diagonal(frames: np.ndarray) -> float:
    lo = frames.reshape(-1, 3).min(axis=0).astype(np.float64)
    hi = frames.reshape(-1, 3).max(axis=0).astype(np.float64)
    return float(np.linalg.norm(hi - lo))


# ---- libstm through pystm ------------------------------------------------------------


class Libstm(Codec):
    """libstm through pystm: the paper's pipeline and its variants."""

    family = "libstm"

    def __init__(self, name, mode, grid):
        import pystm

        self.pystm = pystm
        self.name = name
        self.mode = mode
        self.grid = grid  # list of dicts of encoder keywords

    def sweep(self, frames):
        for params in self.grid:
            label = ", ".join(f"{k} {v}" for k, v in params.items()) or "the default"
            yield label, dict(params)

    def encode(self, frames, faces, **params):
        # A sweep point whose target libstm reports missed (a target at the float32
        # floor) is kept with pystm's warning: the benchmark measures every decode
        # itself, so the curve shows what was achieved, not what was asked.
        return self.pystm.encode(frames, faces, mode=self.mode, accept_miss=True, **params)

    def decode(self, blob, shape, faces, **params):
        with self.pystm.open(blob) as reader:
            return reader[:]

    def position_bytes(self, blob):
        with self.pystm.open(blob) as reader:
            return len(blob) - reader.connectivity_bytes


#: The name of the one-point method that is libstm's default (report.py marks it).
DEFAULT_NAME = "trajectory codec, the default"


def libstm_codecs():
    omegas = [0.9, 0.97, 0.99, 0.997, 0.999, 0.9997, 0.9999, 0.99999, 0.999999]
    quant = [(0.999, 10), (0.9997, 11), (0.9999, 12), (0.99997, 13), (0.99999, 14),
             (0.999997, 15), (0.999999, 16), (0.9999999, 18)]
    kg = [4.0, 2.0, 1.0, 0.5, 0.25, 0.1, 0.05, 0.025]
    sted = [0.1, 0.05, 0.02, 0.01, 0.005]
    bound = [1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5]
    return [
        # The trajectory codec (codec 3, the default; docs/codec.md) in long blocks, by its
        # three rate controls.
        Libstm("trajectory codec, target KG", 2,
               [{"target_kg": t} for t in kg]),
        Libstm("trajectory codec, target STED", 2,
               [{"target_sted": t} for t in sted]),
        Libstm("trajectory codec, error-bounded", 2,
               [{"max_error_rel": b} for b in bound]),
        # Its default (no rate control: the visual default of stm.h), one point: the
        # operating point a user gets.
        Libstm(DEFAULT_NAME, 2, [{}]),
        # The paper's pipeline and its variants (codecs 1 and 2).
        Libstm("libstm adaptive, float32 (the paper)", 1,
               [{"codec": 1, "omega": w} for w in omegas]),
        Libstm("libstm fixed blocks, float32 (Adapted PCA)", 0,
               [{"codec": 1, "omega": w} for w in omegas]),
        Libstm("libstm adaptive, quantized", 1,
               [{"codec": 1, "omega": w, "quant_bits": b} for w, b in quant]),
        Libstm("libstm fixed blocks, quantized", 0,
               [{"codec": 1, "omega": w, "quant_bits": b} for w, b in quant]),
    ]


# ---- error-bounded floating-point compressors ----------------------------------------


class SZ3(Codec):
    """SZ3 (pysz) with an absolute error bound, on the [F, V, 3] array."""

    name = "SZ3 (absolute bound)"
    family = "SZ3"

    def sweep(self, frames):
        d = bbox_diagonal(frames)
        for rel in [1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6]:
            yield f"eb {rel:g} x diag", {"eb": rel * d}

    def encode(self, frames, faces, eb):
        from pysz import sz, szConfig, szErrorBoundMode

        cfg = szConfig()
        cfg.errorBoundMode = szErrorBoundMode.ABS
        cfg.absErrorBound = float(eb)
        comp, _ = sz.compress(np.ascontiguousarray(frames), cfg)
        return comp.tobytes()

    def decode(self, blob, shape, faces, eb):
        from pysz import sz

        out, _ = sz.decompress(np.frombuffer(blob, dtype=np.uint8), np.float32, shape)
        return np.asarray(out, dtype=np.float32).reshape(shape)


class ZFP(Codec):
    """zfp fixed-accuracy mode (zfpy) on the [F, V, 3] array."""

    name = "zfp (fixed accuracy)"
    family = "zfp"

    def sweep(self, frames):
        d = bbox_diagonal(frames)
        for rel in [1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6]:
            yield f"tolerance {rel:g} x diag", {"tolerance": rel * d}

    def encode(self, frames, faces, tolerance):
        import zfpy

        return zfpy.compress_numpy(np.ascontiguousarray(frames), tolerance=float(tolerance))

    def decode(self, blob, shape, faces, tolerance):
        import zfpy

        return np.asarray(zfpy.decompress_numpy(blob), dtype=np.float32).reshape(shape)


class Fpzip(Codec):
    """fpzip with a number of retained bits of precision (32 = lossless)."""

    name = "fpzip (precision bits)"
    family = "fpzip"

    def sweep(self, frames):
        for bits in [10, 12, 14, 16, 18, 20, 22, 24]:
            yield f"precision {bits}", {"precision": bits}

    def encode(self, frames, faces, precision):
        import fpzip

        return fpzip.compress(np.ascontiguousarray(frames), precision=int(precision))

    def decode(self, blob, shape, faces, precision):
        import fpzip

        return np.asarray(fpzip.decompress(blob), dtype=np.float32).reshape(shape)


class DracoFrames(Codec):
    """Draco, one point cloud per frame (vertex order preserved), positions only."""

    name = "Draco per frame (quantization bits)"
    family = "Draco"

    def sweep(self, frames):
        for bits in [8, 10, 12, 14, 16, 18, 20]:
            yield f"{bits} bits", {"bits": bits}

    def encode(self, frames, faces, bits):
        import DracoPy

        parts = []
        for f in frames:
            b = DracoPy.encode(np.ascontiguousarray(f), quantization_bits=int(bits),
                               preserve_order=True)
            parts.append(struct.pack("<I", len(b)) + b)
        return b"".join(parts)

    def decode(self, blob, shape, faces, bits):
        import DracoPy

        out = np.empty(shape, dtype=np.float32)
        pos = 0
        for f in range(shape[0]):
            (n,) = struct.unpack_from("<I", blob, pos)
            pos += 4
            m = DracoPy.decode(blob[pos:pos + n])
            pos += n
            out[f] = np.asarray(m.points, dtype=np.float32).reshape(shape[1], 3)
        return out


# ---- plain PCA baselines in numpy ------------------------------------------------------


def _quantize16(a: np.ndarray) -> bytes:
    """Uniform 16-bit quantization of one matrix: float32 min and step, then codes."""
    a = np.asarray(a, dtype=np.float64)
    lo, hi = float(a.min()), float(a.max())
    step = (hi - lo) / 65535.0 if hi > lo else 1.0
    codes = np.rint((a - lo) / step).astype(np.uint16)
    return struct.pack("<ff", lo, step) + codes.tobytes()


def _dequantize16(buf: bytes, pos: int, count: int):
    lo, step = struct.unpack_from("<ff", buf, pos)
    pos += 8
    codes = np.frombuffer(buf, dtype=np.uint16, count=count, offset=pos)
    return lo + step * codes.astype(np.float64), pos + 2 * count


def _pca_block(block: np.ndarray, energy: float):
    """Shape-space PCA of one block (Alexa & Mueller): rows are frames (3V values),
    the temporal mean shape is removed; k keeps `energy` of the centred energy."""
    X = block.reshape(block.shape[0], -1).astype(np.float64)
    mean = X.mean(axis=0)
    U, S, Vt = np.linalg.svd(X - mean, full_matrices=False)
    e = np.cumsum(S ** 2)
    k = int(np.searchsorted(e, energy * e[-1]) + 1) if e[-1] > 0 else 0
    k = min(k, len(S))
    return mean, (U[:, :k] * S[:k]), Vt[:k]


class NumpyPCA(Codec):
    """PCA of the whole sequence (block=None) or of fixed blocks, float32 or 16-bit
    quantized factors, then zlib (level 6)."""

    family = "PCA (numpy)"

    def __init__(self, block=None, quantized=False):
        self.block = block
        self.quantized = quantized
        scope = "global PCA" if block is None else f"PCA, blocks of {block}"
        self.name = f"{scope}, {'16-bit' if quantized else 'float32'} + zlib"

    def sweep(self, frames):
        # From 0.5: at 0.9 the whole-sequence PCA already met STED 0.01 on robot-dance
        # (its error is smooth), so the rate it needs there was only bounded, and the
        # ratio against it flattered libstm.
        for e in [0.5, 0.7, 0.8, 0.9, 0.99, 0.999, 0.9999, 0.99999, 0.999999, 0.9999999]:
            yield f"energy {e}", {"energy": e}

    def encode(self, frames, faces, energy):
        F = frames.shape[0]
        step = F if self.block is None else self.block
        raw = []
        for f0 in range(0, F, step):
            mean, coeff, basis = _pca_block(frames[f0:f0 + step], energy)
            raw.append(struct.pack("<II", coeff.shape[0], basis.shape[0]))
            for m in (mean, coeff, basis):
                raw.append(_quantize16(m) if self.quantized
                           else np.asarray(m, dtype=np.float32).tobytes())
        return zlib.compress(b"".join(raw), 6)

    def decode(self, blob, shape, faces, energy):
        buf = zlib.decompress(blob)
        F, n = shape[0], shape[1] * 3
        out = np.empty((F, n), dtype=np.float32)
        pos, f0 = 0, 0
        while f0 < F:
            t, k = struct.unpack_from("<II", buf, pos)
            pos += 8
            parts = []
            for count in (n, t * k, k * n):
                if self.quantized:
                    a, pos = _dequantize16(buf, pos, count)
                else:
                    a = np.frombuffer(buf, dtype=np.float32, count=count, offset=pos)
                    pos += 4 * count
                parts.append(np.asarray(a, dtype=np.float64))
            mean, coeff, basis = parts
            block = mean[None, :] + coeff.reshape(t, k) @ basis.reshape(k, n)
            out[f0:f0 + t] = block
            f0 += t
        return out.reshape(shape)


class RawZlib(Codec):
    """float32 positions + zlib, as VTK's XML writers store them."""

    name = "float32 + zlib (VTK XML)"
    family = "raw"

    def sweep(self, frames):
        yield "zlib 6", {}

    def encode(self, frames, faces):
        return zlib.compress(np.ascontiguousarray(frames, dtype="<f4").tobytes(), 6)

    def decode(self, blob, shape, faces):
        return np.frombuffer(zlib.decompress(blob), dtype="<f4").reshape(shape).copy()


def peer_codecs():
    return [SZ3(), ZFP(), Fpzip(), DracoFrames(),
            NumpyPCA(None, False), NumpyPCA(None, True),
            NumpyPCA(25, False), NumpyPCA(25, True), RawZlib()]
