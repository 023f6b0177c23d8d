"""The trajectory codec (codec 3, the default) through pystm: its rate controls, the
error-bounded mode with the bound relative to the whole animation, and the names
accepted for `codec` and `mode`."""

from __future__ import annotations

import numpy as np
import pytest

import pystm

from conftest import load_cut


def _diag(verts: np.ndarray) -> float:
    return pystm.metrics.bbox_diagonal(verts)


def test_default_is_codec_3_at_the_visual_default(bone: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = bone
    data = pystm.encode(verts, faces)
    reader = pystm.open(data)
    assert [s.codec for s in reader.segments] == [3]
    # Bone's triangles in their own order get CONN encoding 4 (0.11.0), so format 1.7;
    # a file without it is 1.6.  The newest version, pystm.FORMAT_VERSION, is 1.8 (a
    # bounded float array, whose blocks may use residual model 1).
    assert reader.format_version == (1, 7) and pystm.FORMAT_VERSION == (1, 8)
    assert reader.params["target_kg"] == 0  # the visual default, recorded
    back = reader[:]
    # The visual default's promises, measured here on what a reader gets.
    assert pystm.metrics.kg_error(verts, back) <= 0.5 * (1 + 1e-4)
    assert pystm.metrics.sted(verts, back, faces) <= 0.01 * (1 + 1e-6)
    ne = pystm.metrics.normal_error(verts, back, faces)
    assert ne.mean <= 1.0 and ne.p95 <= 3.0, ne
    # The encoder measured the same (one segment, frames at the origin).
    assert data.normal_error is not None
    assert data.normal_error.counted == ne.counted
    assert data.normal_error.mean == pytest.approx(ne.mean, rel=1e-9)
    assert data.normal_error.p95 == pytest.approx(ne.p95, rel=1e-9)
    # 0.5.0's default, asked for: KG 0.5 % alone, fewer bits and rougher shading.
    kg_data = pystm.encode(verts, faces, target_kg=0.5)
    kg_back = pystm.open(kg_data)[:]
    assert 0.4 < pystm.metrics.kg_error(verts, kg_back) <= 0.5 * (1 + 1e-4)
    assert len(kg_data) < len(data)
    assert pystm.metrics.normal_error(verts, kg_back, faces).mean > ne.mean
    assert kg_data.normal_error is not None and kg_data.normal_error.counted == 0


def test_normal_targets(bone: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = bone
    verts = verts[:60]
    # Beside a KG target, a normal target tightens it.
    data = pystm.encode(verts, faces, target_kg=1.0, target_normal=0.5, target_normal_p95=1.5)
    ne = pystm.metrics.normal_error(verts, pystm.open(data)[:], faces)
    assert ne.mean <= 0.5 and ne.p95 <= 1.5, ne
    loose = pystm.open(pystm.encode(verts, faces, target_kg=1.0))[:]
    assert pystm.metrics.normal_error(verts, loose, faces).mean > 0.5
    # With a bound or a step the step is set: refused, naming the parameter.
    with pytest.raises(pystm.InvalidArgumentError, match="target_normal"):
        pystm.encode(verts, faces, max_error_rel=1e-3, target_normal=1.0)
    with pytest.raises(pystm.InvalidArgumentError, match="target_normal_p95"):
        pystm.encode(verts, faces, step=0.01, target_normal_p95=2.0)
    # Out of reach: a warning or TargetMissedError naming the normals, never silence.
    with pytest.raises(pystm.TargetMissedError, match="vertex-normal") as e:
        pystm.encode(verts, faces, target_kg=1.0, target_normal=1e-6)
    assert e.value.stats is not None and "normal" in e.value.stats.missed


@pytest.mark.parametrize("target", [1.0, 0.1])
def test_target_kg(target: float) -> None:
    verts, faces = load_cut("robot-dance", 60)
    kg = pystm.metrics.kg_error(verts, pystm.open(pystm.encode(verts, faces,
                                                               target_kg=target))[:])
    assert kg <= target * (1 + 1e-4)


@pytest.mark.parametrize("rel", [1e-3, 1e-4])
def test_max_error_rel_is_relative_to_the_whole_animation(rel: float) -> None:
    verts, faces = load_cut("samba", 40)
    bound = rel * _diag(verts)
    data = pystm.encode(verts, faces, max_error_rel=rel)
    err = np.abs(pystm.open(data)[:].astype(np.float64) - verts.astype(np.float64)).max()
    assert err <= bound
    # The whole animation's diagonal is declared as the reference extent and recorded.
    reader = pystm.open(data)
    assert reader.params["reference_extent"] == _diag(verts)
    assert reader.params["max_error_rel"] == rel
    # The same bound as the absolute one: the same segments, only the header's record
    # of how the bound was given differs.
    absolute = pystm.encode(verts, faces, max_error=float(rel) * _diag(verts))
    assert len(data) == len(absolute) + 16
    np.testing.assert_array_equal(pystm.open(absolute)[:], reader[:])


def test_codec_and_mode_names(bone: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = bone
    assert pystm.encode(verts, faces, codec="paper", mode="adaptive") == \
        pystm.encode(verts, faces, codec=1, mode=1)
    assert pystm.encode(verts, faces, codec="trajectory", mode="long") == \
        pystm.encode(verts, faces)
    # "libstm" is the trajectory codec's former name.
    assert pystm.encode(verts, faces, codec="libstm") == pystm.encode(verts, faces)
    reader = pystm.open(pystm.encode(verts, faces, codec="quantized", mode="fixed"))
    assert {s.codec for s in reader.segments} == {2}
    with pytest.raises(pystm.InvalidArgumentError):
        pystm.encode(verts, faces, codec="zip")
    with pytest.raises(pystm.InvalidArgumentError):
        pystm.encode(verts, faces, max_error_rel=2.0)


def test_step_and_sted(bone: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = bone
    fine = pystm.open(pystm.encode(verts, faces, step=1e-3))[:]
    coarse = pystm.open(pystm.encode(verts, faces, step=1e-2))[:]
    assert pystm.metrics.kg_error(verts, fine) < pystm.metrics.kg_error(verts, coarse)
    encoded = pystm.encode(verts, faces, target_sted=0.02)
    s = pystm.metrics.sted(verts, pystm.open(encoded)[:], faces)
    s = s[0] if isinstance(s, tuple) else s
    assert s <= 0.02 * (1 + 1e-9)
    # The encoder records the STED it verified (one segment here: the file's own).
    assert encoded.stats.ok
    assert encoded.stats.sted == pytest.approx(s, rel=1e-4)
    assert pystm.open(encoded).stats.sted == encoded.stats.sted
    assert "STED" in encoded.stats.describe()


def test_paper_codec_refuses_controls_it_ignores(bone: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = bone
    for control in ({"target_kg": 0.1}, {"target_sted": 0.01}, {"step": 1e-3},
                    {"max_error": 1e-3}, {"target_motion": 1.0}):
        with pytest.raises(pystm.InvalidArgumentError, match="trajectory codec only"):
            pystm.encode(verts, faces, codec="paper", **control)
    assert len(pystm.encode(verts, faces, codec="paper")) > 0
