"""Ground memory in the detailed vehicle: exact state, saved ground, per-contact option."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fmus.tracked_vehicle.errors import ParameterError
from fmus.tracked_vehicle.state_image import StateImage
from fmus.tracked_vehicle.terrain.ground_memory import GroundMemory, default_settings
from fmus.tracked_vehicle.vehicle import VehicleOptions, create_vehicle

DT = 0.02
DRIVE = {"sprocket_torque_left": 2500.0, "sprocket_torque_right": 2500.0}


@pytest.fixture(scope="module")
def driven():
    """A vehicle that has driven 0.3 s on LETE sand, with its state image."""
    veh = create_vehicle(VehicleOptions(soil="lete_sand", initial_speed=2.0, settle=False))
    for _ in range(15):
        veh.step(DT, DRIVE)
    return veh


def test_state_image_with_ground_memory_is_bit_identical(driven):
    image = driven.get_state().to_bytes()
    assert StateImage.from_bytes(image).to_bytes() == image
    first = [driven.step(DT, DRIVE) for _ in range(3)]
    ground_first = driven.memory.to_bytes()
    driven.set_state(StateImage.from_bytes(image))
    again = [driven.step(DT, DRIVE) for _ in range(3)]
    assert first == again
    assert driven.memory.to_bytes() == ground_first


def test_rut_outputs_and_saved_ground_start_a_new_passage(driven, tmp_path):
    out = driven.outputs()
    assert driven.memory.n_tiles > 0
    assert out["rut_depth_left"] >= 0.0 and out["rut_depth_right"] >= 0.0
    path = driven.memory.save(tmp_path / "ground_state.npz")
    second = create_vehicle(
        VehicleOptions(soil="lete_sand", initial_speed=2.0, settle=False, ground_state=str(path))
    )
    coords, cells = second.memory.used()
    old_coords, old_cells = GroundMemory.load(path).used()
    assert np.array_equal(coords, old_coords)
    assert np.array_equal(cells[..., :2], old_cells[..., :2])  # rut and depth kept
    assert np.all(cells[..., 2:] == 0.0)  # shear: a new passage


def test_first_settled_footprint_fits_the_tile_reservation_at_a_finer_cell():
    """At a 12.5 mm cell the first step after settling lays the whole settled footprint of
    both tracks: more tiles than the data file's fixed margin (it stopped at t = 0.01 s with
    "ran out of free tiles"). The reservation from the links' bounds and the cell holds it."""
    settings = default_settings()
    fine = GroundMemory(dataclasses.replace(settings, cell=0.5 * settings.cell))
    veh = create_vehicle(VehicleOptions(soil="lete_sand", initial_speed=2.0, ground_state=fine))
    for _ in range(3):
        veh.step(0.01, DRIVE)
    assert veh.memory.n_tiles > settings.margin  # the footprint needed more than the margin
    assert not veh.memory.overflowed()


def test_per_contact_keeps_no_memory_and_refuses_a_ground_state(tmp_path):
    veh = create_vehicle(
        VehicleOptions(
            soil="lete_sand", initial_speed=2.0, settle=False, shear_memory="per_contact"
        )
    )
    assert veh.memory is None
    out = veh.step(DT, DRIVE)
    assert out["rut_depth_left"] == 0.0 == out["rut_depth_right"]
    with pytest.raises(ParameterError, match="shear_memory"):
        create_vehicle(
            VehicleOptions(
                soil="lete_sand", initial_speed=2.0, settle=False, shear_memory="sometimes"
            )
        )
    with pytest.raises(ParameterError, match="ground_state_file"):
        create_vehicle(
            VehicleOptions(
                soil="lete_sand",
                initial_speed=2.0,
                settle=False,
                shear_memory="per_contact",
                ground_state=str(tmp_path / "x.npz"),
            )
        )


def test_per_contact_reproduces_the_paper_model_of_before_the_ground_memory():
    """shear_memory = 'per_contact' gives back the numbers of b30c6a2 (the same on d64b4bd,
    the vehicle face, for an unsettled start) bit for bit; only the slip changes, by its new
    track-speed definition: 1 − s_new = (1 − s_old)·R_p/(N p/2π)."""
    import json
    from pathlib import Path

    ref = json.loads((Path(__file__).parents[1] / "data" / "per_contact_b30c6a2.json").read_text())
    for soil, old in zip(ref["soils"], ref["outputs"], strict=True):
        veh = create_vehicle(
            VehicleOptions(soil=soil, initial_speed=2.0, settle=False, shear_memory="per_contact")
        )
        for _ in range(25):
            out = veh.step(
                0.02,
                {
                    "sprocket_torque_left": 2500.0,
                    "sprocket_torque_right": 2400.0,
                    "drawbar_force": 5000.0,
                },
            )
        g = veh.data.geometry
        for name, value in old.items():
            if name.startswith("slip"):
                expected = 1.0 - (1.0 - value) * g.pitch_radius / g.chain_radius
                assert out[name] == pytest.approx(expected, abs=1e-14), name
            else:
                assert out[name] == value, name
