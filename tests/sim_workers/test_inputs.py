"""Bad inputs are refused with a message that names the problem; variants round-trip through JSON."""

from __future__ import annotations

import json
import math

import pytest
from dogbo_sim.contract import JobSpec
from dogbo_sim.dog import DogThresholds
from dogbo_sim.fields import TICK_SECONDS
from dogbo_sim.profiles import NAMED_PROFILES, ProfileError, SpeedProfile
from dogbo_sim.spaces import RAIBERT_PARAMETERS, ParameterError, get_space
from dogbo_sim.variants import InitialOffsets, ModelVariant
from pydantic import ValidationError

DEFAULT_5D = [0.16, 0.3, 0.1, -1000.0, -150.0]

# ------------------------------------------------------------------------------------------------- spaces


def test_spaces_and_defaults():
    s5, s9 = get_space("raibert5d"), get_space("raibert9d")
    assert s5.names == ["k", "T", "C", "K_pt", "K_dt"]
    assert s9.names == ["k", "T", "C", "K_pt", "K_dt", "theta_des", "z_des", "K_pz", "K_dz"]
    assert s5.defaults == DEFAULT_5D
    assert s9.defaults == [*DEFAULT_5D, 0.1, 1.05, 3000.0, 300.0]
    assert s5.validate([1, 0.7, 0.1, -200, -50]) == [1.0, 0.7, 0.1, -200.0, -50.0]
    # Parameters outside the space keep their defaults.
    full = s5.full_raibert([0.2, 0.4, 0.05, -500, -100])
    assert full == {"k": 0.2, "T": 0.4, "C": 0.05, "K_pt": -500.0, "K_dt": -100.0,
                    "theta_des": 0.1, "z_des": 1.05, "K_pz": 3000.0, "K_dz": 300.0}


def test_unit_mapping_round_trip():
    s = get_space("raibert9d")
    assert s.from_unit([0.0] * 9).tolist() == [p.low for p in RAIBERT_PARAMETERS]
    assert s.from_unit([1.0] * 9).tolist() == [p.high for p in RAIBERT_PARAMETERS]
    assert s.to_unit(s.defaults)[3] == pytest.approx(0.0)  # K_pt default is its low bound -1000
    assert s.from_unit(s.to_unit(s.defaults)).tolist() == pytest.approx(s.defaults)


def test_unknown_space():
    with pytest.raises(ParameterError, match=r"unknown controller space 'raibert7d'; known: raibert5d, raibert9d"):
        get_space("raibert7d")


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ([0.5, 0.3, 0.0, -1000.0], "space 'raibert5d' takes 5 parameters (k, T, C, K_pt, K_dt), got 4"),
        ([*DEFAULT_5D, 0.0], "takes 5 parameters (k, T, C, K_pt, K_dt), got 6"),
        ([], "got 0"),
        ([math.nan, 0.3, 0.0, -1000.0, -150.0], "parameter 'k' must be finite, got nan"),
        ([0.5, math.inf, 0.0, -1000.0, -150.0], "parameter 'T' must be finite, got inf"),
        ([0.5, 0.3, 0.0, -1000.0, -math.inf], "parameter 'K_dt' must be finite, got -inf"),
        ([0.5, 0.3, 0.0, -100.0, -150.0], "parameter 'K_pt' = -100.0 is outside its bounds [-1000.0, -200.0]"),
        ([0.5, 0.3, 0.0, -1000.5, -150.0], "parameter 'K_pt' = -1000.5 is outside"),
        ([1.01, 0.3, 0.0, -1000.0, -150.0], "parameter 'k' = 1.01 is outside its bounds [0.0, 1.0]"),
        ([0.5, 0.05, 0.0, -1000.0, -150.0], "parameter 'T' = 0.05 is outside its bounds [0.1, 0.7]"),
        ([0.5, 0.3, -0.01, -1000.0, -150.0], "parameter 'C' = -0.01 is outside"),
        (["fast", 0.3, 0.0, -1000.0, -150.0], "parameter 'k' must be a number, got 'fast'"),
        ([None, 0.3, 0.0, -1000.0, -150.0], "parameter 'k' must be a number, got None"),
    ],
)
def test_bad_parameters_5d(values, message):
    with pytest.raises(ParameterError) as err:
        get_space("raibert5d").validate(values)
    assert message in str(err.value)


@pytest.mark.parametrize(
    ("index", "value", "name"),
    [(5, 1.0, "theta_des"), (6, 0.5, "z_des"), (7, 4000.0, "K_pz"), (8, 99.0, "K_dz")],
)
def test_bad_parameters_9d(index, value, name):
    values = get_space("raibert9d").defaults
    values[index] = value
    with pytest.raises(ParameterError, match=f"parameter '{name}' = {value} is outside its bounds"):
        get_space("raibert9d").validate(values)


def test_bounds_are_inclusive():
    s = get_space("raibert5d")
    assert s.validate([0.0, 0.1, 0.0, -1000.0, -200.0]) == [0.0, 0.1, 0.0, -1000.0, -200.0]
    assert s.validate([1.0, 0.7, 0.1, -200.0, -50.0]) == [1.0, 0.7, 0.1, -200.0, -50.0]


# ----------------------------------------------------------------------------------------------- profiles


def test_profile_parse_and_targets():
    p = SpeedProfile.parse("paper5d")
    assert p.segments == ((0.4, 15), (1.0, 15), (0.2, 15), (0.0, 5))
    assert p.total_steps == 50
    assert [p.target(i) for i in (0, 14, 15, 29, 30, 44, 45, 49, 50, 1000)] == [
        0.4, 0.4, 1.0, 1.0, 0.2, 0.2, 0.0, 0.0, 0.0, 0.0,
    ]
    q = SpeedProfile.parse(" 0.4 x 2 , -0.3x1 ")
    assert q.segments == ((0.4, 2), (-0.3, 1))
    assert [q.target(i) for i in range(4)] == [0.4, 0.4, -0.3, -0.3]
    constant = SpeedProfile.parse("0.5")
    assert constant.segments == ((0.5, None),)
    assert constant.total_steps is None
    assert constant.target(10_000) == 0.5
    assert SpeedProfile.parse(".5x3").segments == ((0.5, 3),)


def test_named_profiles():
    assert SpeedProfile.parse("speed-up-down").segments == ((0.4, 15), (0.6, 15), (1.0, 15), (0.6, 15), (0.2, 15))
    assert SpeedProfile.parse("speed-up-down").total_steps == 75
    for name, text in NAMED_PROFILES.items():
        assert SpeedProfile.parse(name).segments == SpeedProfile.parse(text).segments


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("0.4x", "segment 1 '0.4x' is malformed; write SPEEDxSTEPS like '0.4x15'"),
        ("abc", "segment 1 'abc' is malformed"),
        ("0.4x15,abc", "segment 2 'abc' is malformed"),
        ("0.4x15,,0.2x3", "segment 2 '' is malformed"),
        ("0.4x15,0.5", "segment 2 '0.5' has no step count; only a single-speed profile may omit it"),
        ("", "speed profile is empty"),
        ("   ", "speed profile is empty"),
        ("0.4x0", "segment 1 '0.4x0' has zero steps"),
        ("9x3", "segment 1: speed 9.0 is outside [-3.0, 3.0] m/s"),
        ("0.4x3,-3.5x2", "segment 2: speed -3.5 is outside"),
        ("nan", "malformed"),
        ("inf", "malformed"),
        ("0.4x1.5", "malformed"),
        ("0.4x-2", "malformed"),
    ],
)
def test_malformed_profiles(text, message):
    with pytest.raises(ProfileError) as err:
        SpeedProfile.parse(text)
    assert message in str(err.value)


# ------------------------------------------------------------------------------------------------ JobSpec


def test_jobspec_defaults():
    spec = JobSpec(space="raibert5d")
    assert spec.params == "default"
    assert spec.profile == "0.5"
    assert spec.seconds == 5.0
    assert spec.variant == ModelVariant()
    assert spec.thresholds == DogThresholds()
    assert spec.parameter_values() == DEFAULT_5D
    g = spec.gains()
    assert (g.k, g.T, g.C, g.K_pt, g.K_dt, g.theta_des, g.z_des, g.K_pz, g.K_dz) == (
        0.16, 0.3, 0.1, -1000.0, -150.0, 0.1, 1.05, 3000.0, 300.0,
    )
    g = JobSpec(space="raibert5d", params=[0.2, 0.4, 0.05, -500, -100]).gains()
    assert (g.k, g.T, g.K_pt, g.z_des) == (0.2, 0.4, -500.0, 1.05)


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"space": "raibert7d"}, "unknown controller space 'raibert7d'"),
        ({"params": [0.5, 0.3]}, "space 'raibert5d' takes 5 parameters (k, T, C, K_pt, K_dt), got 2"),
        ({"params": [math.nan, 0.3, 0.0, -1000.0, -150.0]}, "parameter 'k' must be finite"),
        ({"params": [0.5, 0.3, 0.0, -1000.0, math.inf]}, "parameter 'K_dt' must be finite"),
        ({"params": [0.5, 0.3, 0.0, -100.0, -150.0]}, "parameter 'K_pt' = -100.0 is outside its bounds"),
        ({"profile": "0.4x"}, "'0.4x' is malformed"),
        ({"profile": "abc"}, "'abc' is malformed"),
        ({"profile": "0.4x15,0.5"}, "has no step count"),
        ({"profile": ""}, "speed profile is empty"),
        ({"profile": "0.4x0"}, "has zero steps"),
        ({"profile": "9x3"}, "speed 9.0 is outside"),
        ({"seconds": 0}, "greater than or equal to 0.001"),
        ({"seconds": 1e-300}, "greater than or equal to 0.001"),
        ({"seconds": 0.0009}, "greater than or equal to 0.001"),
        ({"seconds": 121}, "less than or equal to 120"),
        ({"trajectory_hz": 0.5}, "greater than or equal to 1"),
        ({"trajectory_hz": 500}, "less than or equal to 200"),
        ({"params": "defaults"}, "default"),
        ({"bogus": 1}, "Extra inputs are not permitted"),
        ({"thresholds": {"swing_rise": 0}}, "greater than 0"),
        ({"thresholds": {"swing": 0.1}}, "Extra inputs are not permitted"),
        ({"variant": {"torso_mass_scale": 5.0}}, "less than 3"),
    ],
)
def test_bad_jobspecs(fields, message):
    with pytest.raises(ValidationError) as err:
        JobSpec(**{"space": "raibert5d", **fields})
    assert message in str(err.value)


def test_the_shortest_run_is_one_control_tick():
    """``seconds`` is at least one tick of the simulator: that run has a result (a two-sample log, scored),
    while a shorter one would run no tick and leave a log nothing can score."""
    from dogbo_sim.contract import evaluate
    from dogbo_sim.simulation import DT

    assert TICK_SECONDS == DT
    for space in ("raibert5d", "vnmc50"):
        result = evaluate(JobSpec(space=space, profile="0.4x10", seconds=TICK_SECONDS, keep_log=True))
        assert len(result.log.t) >= 2 and math.isfinite(result.dog.phi) and math.isfinite(result.costs.hardware)
    assert JobSpec.model_json_schema()["properties"]["seconds"]["minimum"] == TICK_SECONDS


def test_jobspec_9d_bounds_checked():
    with pytest.raises(ValidationError, match=r"parameter 'z_des' = 1\.5 is outside"):
        JobSpec(space="raibert9d", params=[*DEFAULT_5D, 0.0, 1.5, 3000.0, 300.0])
    # A 5-vector is the wrong length for the 9-D space.
    with pytest.raises(ValidationError, match="takes 9 parameters"):
        JobSpec(space="raibert9d", params=DEFAULT_5D)


def test_jobspec_json_round_trip():
    spec = JobSpec(space="raibert9d", params=[*DEFAULT_5D, 0.1, 1.0, 2000.0, 200.0], profile="paper5d",
                   seconds=30, variant=ModelVariant.perturbed(3), trajectory_hz=50)
    again = JobSpec.model_validate_json(spec.model_dump_json())
    assert again == spec
    assert again.variant.torso_mass_scale == spec.variant.torso_mass_scale


# ----------------------------------------------------------------------------------------------- variants


def test_variant_json_round_trip():
    v = ModelVariant(torso_mass_scale=1.15, leg_mass_scale=0.9, sea_stiffness=4000.0, control_delay_ms=5,
                     sensor_noise_std=0.001, noise_seed=7,
                     initial=InitialOffsets(hip_height=0.02, pitch=-0.1, forward_speed=0.3))
    text = v.model_dump_json()
    assert json.loads(text)["initial"] == {"hip_height": 0.02, "pitch": -0.1, "forward_speed": 0.3}
    again = ModelVariant.model_validate_json(text)
    assert again == v
    assert again.model_dump() == v.model_dump()
    assert not again.is_nominal
    assert ModelVariant.model_validate_json(ModelVariant().model_dump_json()).is_nominal
    assert ModelVariant.model_validate_json("{}") == ModelVariant()


def test_perturbed_is_deterministic_and_within_15_percent():
    scales = ("torso_mass_scale", "leg_mass_scale", "boom_mass_scale", "torso_inertia_scale")
    seen = set()
    for seed in range(20):
        a, b = ModelVariant.perturbed(seed), ModelVariant.perturbed(seed)
        assert a == b
        assert a.noise_seed == seed
        values = [getattr(a, name) for name in scales]
        assert all(0.85 <= x <= 1.15 for x in values), values
        assert len(set(values)) == 4  # four independent draws
        # Everything else stays nominal.
        assert a.model_copy(update={**dict.fromkeys(scales, 1.0), "noise_seed": 0}) == ModelVariant()
        seen.add(tuple(values))
    assert len(seen) == 20  # different seeds, different robots
    assert ModelVariant.perturbed(1) != ModelVariant.perturbed(2)
    small = ModelVariant.perturbed(5, fraction=0.01)
    assert all(0.99 <= getattr(small, name) <= 1.01 for name in scales)


@pytest.mark.parametrize(
    "text",
    [
        '{"torso_mass": 1.1}',
        '{"torso_mass_scale": 1.1, "colour": "red"}',
        '{"initial": {"yaw": 0.1}}',
    ],
)
def test_unknown_variant_fields_rejected(text):
    with pytest.raises(ValidationError, match="Extra inputs are not permitted"):
        ModelVariant.model_validate_json(text)


def test_unknown_variant_keyword_rejected():
    with pytest.raises(ValidationError, match="torso_mass"):
        ModelVariant(torso_mass=1.1)


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"torso_mass_scale": 0.3}, "greater than 0.3"),
        ({"leg_mass_scale": 3.0}, "less than 3"),
        ({"control_delay_ms": 51}, "less than or equal to 50"),
        ({"sensor_noise_std": -0.1}, "greater than or equal to 0"),
        ({"initial": {"pitch": 0.5}}, "less than or equal to 0.3"),
        ({"noise_seed": 2**53}, "less than or equal to 9007199254740991"),
    ],
)
def test_out_of_range_variants(fields, message):
    with pytest.raises(ValidationError) as err:
        ModelVariant(**fields)
    assert message in str(err.value)


def test_variant_is_frozen():
    v = ModelVariant()
    with pytest.raises(ValidationError):
        v.torso_mass_scale = 2.0
