"""Units at the edges: exact conversions, clear errors for malformed or mismatched units."""

import math

import pytest

from towline.errors import InputError
from towline.units import parse


@pytest.mark.parametrize(
    "text, kind, si",
    [
        ("6kn", "speed", 6 * 1852 / 3600),
        ("6 knots", "speed", 6 * 1852 / 3600),
        ("1000ft", "length", 304.8),
        ("0.5in", "length", 0.0127),
        ("0.3lbf/ft", "force_per_length", 0.3 * 4.4482216152605 / 0.3048),
        ("250lbf", "force", 250 * 4.4482216152605),
        ("2ft/s", "speed", 0.6096),
        ("1.2e7N", "stiffness", 1.2e7),
        ("3.5", "length", 3.5),
        (12.0, "mass", 12.0),
        ("inf", "length", math.inf),
    ],
)
def test_exact_conversions(text, kind, si):
    assert parse(text, kind, "f") == pytest.approx(si, rel=1e-15, abs=0)


def test_temperatures():
    assert parse("50F", "temperature", "t") == pytest.approx(10.0, abs=1e-12)
    assert parse("73F", "temperature", "t") == pytest.approx(22.777777777777, abs=1e-9)
    assert parse("283.15K", "temperature", "t") == pytest.approx(10.0, abs=1e-12)


@pytest.mark.parametrize(
    "text, kind, words",
    [
        ("6lbf", "speed", ["tow.speed", "'6lbf'", "unit of force"]),
        ("6 furlongs", "length", ["unknown unit 'furlongs'"]),
        ("abc", "length", ["tow.speed", "length"]),
        ("nan", "length", ["'nan'"]),
        (True, "length", ["True"]),
    ],
)
def test_bad_units_name_field_value_and_allowed(text, kind, words):
    with pytest.raises(InputError) as e:
        parse(text, kind, "tow.speed")
    msg = str(e.value)
    assert msg.startswith("tow.speed = ")
    for w in words:
        if w.startswith("tow.speed") or w.startswith("'") or w == "True":
            assert w in msg
        else:
            assert w in msg


def test_conversion_is_correctly_rounded():
    from fractions import Fraction

    assert parse("6kn", "speed", "f") == float(Fraction(6 * 1852, 3600))
    assert parse("0.3lbf/ft", "force_per_length", "f") == float(
        Fraction("0.3") * Fraction("4.4482216152605") / Fraction("0.3048"))
