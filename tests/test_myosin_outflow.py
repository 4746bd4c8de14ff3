"""The bound-myosin balance: what the transport loses leaves through the boundary, and the series
column ``myosin_outflow`` says how much (total_myosin + myosin_outflow constant to round-off), on
FD, FEM (P0 and limited P1-DG) and 3D; a spread cell on glass keeps its myosin."""

import numpy as np
import pytest

import femfib
from femfib.scene import scene_to_dict

ROUND_OFF = 1e-12


def balance(run):
    tot = np.asarray(run.series["total_myosin"])
    out = np.asarray(run.series["myosin_outflow"])
    sign = np.sign(tot[0])  # the expanding case below carries m < 0
    assert out[0] == 0.0 and np.all(sign * np.diff(out) >= -ROUND_OFF * abs(tot[0]))  # it only accumulates
    return out[-1] / tot[0], np.abs(tot + out - tot[0]).max() / abs(tot[0])


def expanding(method, **solver):
    """A negative active stress spreads the network outward, through the no-stress edges, so bound
    myosin leaves (the balance is linear in m: its sign does not matter to the check)."""
    return {
        "name": "expanding",
        "domain": {"shape": "rectangle"},
        "network": {},
        "myosin": {
            "alpha": 0.5,
            "beta": 0.5,
            "d0": 0.01,
            "bound": [{"gaussian": {"center": [0.5, 0.5], "width": 0.3, "amplitude": -1.0}}],
            "free": [{"gaussian": {"center": [0.5, 0.5], "width": 0.3, "amplitude": -1.0}}],
        },
        "time": {"dt": 0.01, "end": 0.5},
        "solver": {"method": method, "grid": 32, "mesh_size": 0.08, **solver},
    }


@pytest.mark.parametrize("method", ["fd", "fem"])
def test_what_leaves_through_the_edges_is_counted(method):
    out, drift = balance(femfib.simulate(femfib.load_scene(expanding(method)), progress=False))
    assert out > 1e-3  # a real outflow, not a vacuous balance
    assert drift < ROUND_OFF


def test_limited_p1_dg_outflow_of_a_cell_with_fibers():
    d = scene_to_dict(femfib.load_scene(femfib.builtin_scenes()["motile-cell"]))
    d["time"]["end"] = 0.3
    d["solver"]["myosin_order"] = 1
    out, drift = balance(femfib.simulate(femfib.load_scene(d), progress=False))
    assert out > 1e-4
    assert drift < ROUND_OFF


def spread_cell(contact, order):
    d = scene_to_dict(femfib.load_scene(femfib.builtin_scenes()["spread-cell"]))
    d["time"]["end"] = 0.2
    d["event"] = []
    d["network"]["basal_contact"] = contact
    d["solver"]["myosin_order"] = order
    return femfib.load_scene(d)


@pytest.mark.parametrize("order", [0, 1])
def test_a_spread_cell_keeps_its_myosin_on_glass_and_loses_it_into_a_penetrable_substrate(order):
    out, drift = balance(femfib.simulate(spread_cell("no-penetration", order), progress=False))
    assert drift < ROUND_OFF and out < 1e-8
    out, drift = balance(femfib.simulate(spread_cell("friction", order), progress=False))
    assert drift < ROUND_OFF and out > 1e-2  # 3.6 % in 0.2 time units (P0)
