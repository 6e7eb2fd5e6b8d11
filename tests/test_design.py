import math

import pytest

from orthorobots import PRESETS, Design, InvalidParameter, UnknownPreset, preset


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [({"d4": 0.0}, "d4"), ({"d4": -1.0}, "d4"), ({"d4": 1.0, "d2": -0.1}, "d2"), ({"d4": math.nan}, "d4"),
     ({"d4": 1.0, "r3": math.inf}, "r3"), ({"d4": "x"}, "d4")],
)
def test_invalid_lengths_name_the_parameter(kwargs, name):
    with pytest.raises(InvalidParameter, match=rf"^{name}=") as info:
        Design(**kwargs)
    assert info.value.name == name
    assert info.value.allowed


@pytest.mark.parametrize(
    ("design", "family", "kind"),
    [
        (Design(d3=4, d4=2.2), "d3,d4", "B1"),
        (Design(d3=2, d4=2.2), "d3,d4", None),  # B2 side of d3 = d4
        (Design(d3=2.2, d4=2.2), "d3,d4", None),  # the transition itself
        (Design(r2=1, d4=1.5), "r2,d4", "C"),
        (Design(d2=4, d4=4), "d2,d4", "E"),
        (Design(d3=4, r3=1, d4=2.5), "d3,r3,d4", "G"),
        (Design(r2=4, r3=1, d4=4), "r2,r3,d4", "H"),
        (Design(d2=1, d3=2, r2=1, d4=1.5), "d2,d3,r2,d4", None),
        (Design(d2=1, d3=2, r2=1, r3=0.5, d4=1.5), None, None),
        (Design(d4=1), "d4", None),
    ],
)
def test_family_and_type(design, family, kind):
    assert design.family == family
    assert design.type == kind
    assert isinstance(design.describe_type(), str)


def test_always_singular_family_is_said_plainly():
    d = Design(r3=1, d4=1)
    assert d.always_singular and d.type is None
    assert "always singular" in d.describe_type()


def test_presets_have_exact_names_and_values():
    assert set(PRESETS) == {"fig4-C", "fig12-B1", "fig12-C", "fig12-E", "fig12-G", "fig12-H"}
    assert preset("fig4-C") == Design(r2=1, d4=1.5)
    assert preset("fig12-G") == Design(d3=4, d4=2.5, r3=1)
    for name, design in PRESETS.items():
        assert design.type == name.split("-")[1]


def test_unknown_preset_lists_the_known_ones():
    with pytest.raises(UnknownPreset, match="fig12-C"):
        preset("fig13")


def test_dict_round_trip_and_scaling():
    d = Design(d2=0.5, d3=1, r2=0, r3=2, d4=1.5)
    assert Design.from_dict(d.as_dict()) == d
    assert d.scaled(2.0).as_tuple() == tuple(2 * v for v in d.as_tuple())
    with pytest.raises(InvalidParameter, match="d5"):
        Design.from_dict({"d4": 1.0, "d5": 2.0})
