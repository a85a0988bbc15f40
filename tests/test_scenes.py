"""Scenes are data: initial states and parameter checks."""

import numpy as np
import pytest

from pictune.scenes import SceneError, cell_volumes, get_scene, scene_names


def test_paper_scene_is_the_stated_reading_of_fig1():
    """rho = 1, v = 0, T = T0 (1 + A exp(-(r/r_h)^2)) with ambient sound speed 5/3."""
    s = get_scene("paper")
    assert (s.geometry, s.length, s.t_end, s.gamma) == ("spherical", 1.0, 0.35, 5 / 3)
    assert s.params["A"] == 9 and s.params["r_h"] == 0.1
    assert s.ambient_sound_speed == pytest.approx(5 / 3, rel=1e-14)
    assert len(s.snapshots) == 36 and s.snapshots[-1] == 0.35
    edges = np.linspace(0, 1, 2001)
    init = s.initial_state(edges)
    assert np.all(init.density == 1) and np.all(init.velocity == 0)
    # eps = T / (gamma - 1): at the centre T -> 10 T0, far away T -> T0 (cell averages, so the first
    # cell of width 5e-4 differs from the point value by (r/r_h)^2 ~ 1e-5).
    temp = init.specific_internal_energy * (s.gamma - 1)
    assert temp[0] == pytest.approx(10 * 5 / 3, rel=1e-4)
    assert temp[-1] == pytest.approx(5 / 3, rel=1e-12)


def test_cell_averages_conserve_the_integral():
    """The quadrature of the hot spot's energy agrees on a coarse and a fine mesh to 1e-10."""
    s = get_scene("paper")
    energy = []
    for n in (50, 5000):
        edges = np.linspace(0, 1, n + 1)
        init = s.initial_state(edges)
        energy.append(np.sum(init.density * init.specific_internal_energy * cell_volumes(edges, "spherical")))
    assert energy[0] == pytest.approx(energy[1], rel=1e-10)


def test_sedov_energy_is_deposited_exactly():
    s = get_scene("sedov")
    edges = np.linspace(0, 1, 101)
    init = s.initial_state(edges)
    vol = cell_volumes(edges, "spherical")
    e = np.sum(init.density * init.specific_internal_energy * vol)
    k = s.params["blast_cells"]
    ambient = s.params["p0"] / (s.gamma - 1) * vol[k:].sum()
    assert e == pytest.approx(1.0 + ambient, rel=1e-14)
    blast_p = (s.gamma - 1) * init.specific_internal_energy[0]
    assert blast_p / s.params["p0"] > 1e6


def test_sod_states():
    s = get_scene("sod")
    init = s.initial_state(np.linspace(0, 1, 11))
    assert s.geometry == "planar" and s.gamma == 1.4
    assert init.density[:5].tolist() == [1.0] * 5 and init.density[5:].tolist() == [0.125] * 5
    assert init.specific_internal_energy[0] == pytest.approx(1 / 0.4 / 1.0)


@pytest.mark.parametrize(
    "kwargs, key",
    [
        ({"A": -1}, "A"),
        ({"r_h": 0}, "r_h"),
        ({"gamma": 1.0}, "gamma"),
        ({"t_end": -1}, "t_end"),
        ({"bogus": 1}, "bogus"),
        ({"snapshots": [0.5]}, "snapshots"),
        ({"A": float("nan")}, "A"),
    ],
)
def test_invalid_overrides_name_the_key(kwargs, key):
    with pytest.raises(SceneError, match=key):
        get_scene("paper", **kwargs)


def test_unknown_scene_lists_the_valid_ones():
    with pytest.raises(SceneError, match="valid scenes: " + ", ".join(scene_names())):
        get_scene("nope")


def test_explicit_snapshots_keep_the_end_time():
    s = get_scene("paper", snapshots=[0.1, 0.2])
    assert s.snapshots == (0.1, 0.2, 0.35)
