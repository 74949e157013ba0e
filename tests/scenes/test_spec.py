import pytest

from scenes import ApartmentSpec, SpecError, generate, preset
from scenes.errors import UnknownNameError
from scenes.spec import PRESETS


def test_defaults_are_valid_and_round_trip():
    spec = ApartmentSpec(seed=4, program=["kitchen", "bedroom"], footprint=[9, 7])
    assert spec.program == ("kitchen", "bedroom")
    assert ApartmentSpec.from_dict(spec.to_dict()) == spec


@pytest.mark.parametrize("kwargs, field, text", [
    ({"footprint": (-5.0, 8.0)}, "footprint", "must be in [2.0, 200.0]"),
    ({"wall_thickness": -0.1}, "wall_thickness", "must be in [0.06, 0.4]"),
    ({"floors": 0}, "floors", "must be in [1, 5]"),
    ({"floors": 2.5}, "floors", "must be an integer"),
    ({"seed": -1}, "seed", "must be in [0,"),
    ({"clutter": 1.5}, "clutter", "must be in [0.0, 1.0]"),
    ({"door_width": float("nan")}, "door_width", "finite number"),
    ({"rooms": 3, "floors": 2}, "rooms", "rooms >= 4"),
    ({"rooms": 4, "program": ("kitchen",)}, "rooms", "either rooms or program"),
    ({"program": ()}, "program", "at least one room type"),
    ({"program": ("garage", "garage")}, "program", "at most one garage"),
])
def test_invalid_specs_name_the_field(kwargs, field, text):
    with pytest.raises(SpecError) as e:
        ApartmentSpec(**kwargs)
    assert e.value.field == field
    assert f"spec field {field!r}" in str(e.value)
    assert text in str(e.value)


def test_unknown_room_type_suggests_the_nearest():
    with pytest.raises(SpecError, match=r"unknown room type 'bedrom'\. Did you mean 'bedroom'\?"):
        ApartmentSpec(program=("kitchen", "bedrom"))


def test_program_that_cannot_fit_the_footprint_fails_at_construction():
    with pytest.raises(SpecError) as e:
        ApartmentSpec(program=("living_room", "kitchen", "bedroom", "bedroom"), footprint=(5.0, 5.0))
    assert e.value.field == "footprint"
    assert "25.0 m^2" in str(e.value) and "at least 34.0 m^2" in str(e.value)


def test_sampled_program_too_big_for_footprint_fails_before_geometry():
    # Area alone would fit (9 x 4 m), but no corridor layout is 4 m deep.
    with pytest.raises(SpecError) as e:
        generate(ApartmentSpec(seed=1, rooms=6, floors=1, footprint=(9.0, 4.0)))
    assert e.value.field == "footprint"
    assert "too shallow" in str(e.value)


def test_unknown_spec_key_and_preset():
    with pytest.raises(SpecError, match="Did you mean 'floors'"):
        ApartmentSpec.from_dict({"flors": 2})
    with pytest.raises(UnknownNameError, match="Did you mean 'small'"):
        preset("smal")


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_every_preset_generates(name):
    spec = preset(name, seed=2)
    scene = generate(spec)
    assert len(scene.rooms) == spec.rooms
    assert len(scene.floors) == spec.floors
