"""Ranges of the planner's dimensioned settings: tiny steps, huge budgets and odd rates fail."""

import pytest
import yaml

from prunebot.errors import ConfigError
from prunebot.planning.ik import IKSettings
from prunebot.planning.planning_settings import PlanningSettings
from prunebot.settings import load_settings, shipped_settings_path

# (path in config/planning.yaml, bad value, a fragment of the message)
OUT_OF_RANGE = [
    (["candidates", "waypoint_spacing_m"], 1e-9, "greater than or equal to 0.0001"),
    (["candidates", "region_spacing_m"], 1e-9, "greater than or equal to 0.0001"),
    (["candidates", "azimuth_step_deg"], 1e-5, "greater than or equal to 0.01"),
    (["candidates", "tilt_step_deg"], 1e-5, "greater than or equal to 0.01"),
    (["candidates", "ik_time_budget_s"], 1e4, "less than or equal to 600"),
    (["candidates", "max_samples_checked"], 0, "greater than or equal to 1"),
    (["collision", "capsule_piece_length_m"], 1e-7, "greater than or equal to 0.0001"),
    (["collision", "mesh_chunk_size_m"], 1e-9, "greater than or equal to 0.0001"),
    (["collision", "margin_m"], 5.0, "less than or equal to 1"),
    (["transit", "check_step_deg"], 1e-9, "greater than or equal to 0.01"),
    (["transit", "check_step_deg"], 120.0, "less than or equal to 90"),
    (["transit", "spline_waypoint_step_rad"], 1e-9, "greater than or equal to 0.000174"),
    (["transit", "rrt_max_checks"], 0, "greater than or equal to 1"),
    (["transit", "simplify_max_checks"], -1, "greater than or equal to 0"),
    (["timing", "default_rate_hz"], 0.5, "greater than or equal to 1"),
    (["timing", "default_rate_hz"], 1e5, "less than or equal to 10000"),
    (["timing", "controller_rate_hz", "ur5_shear"], 0.0, "greater than or equal to 1"),
    (["gate", "jerk_tolerance"], -0.1, "greater than or equal to 0"),
    (["ordering", "local_search_time_s"], 3600.0, "less than or equal to 600"),
    (["localisation", "region", "step_m"], 1e-6, "greater than or equal to 0.0001"),
    (["perceived_vine", "step_m"], 1e-6, "greater than or equal to 0.0001"),
    (["perceived_vine", "min_step_px"], 0.01, "greater than or equal to 0.5"),
]


@pytest.mark.parametrize(
    ("where", "value", "fragment"), OUT_OF_RANGE, ids=[".".join(r[0]) for r in OUT_OF_RANGE]
)
def test_an_out_of_range_value_names_the_file_and_key(tmp_path, where, value, fragment):
    data = yaml.safe_load(shipped_settings_path(PlanningSettings).read_text(encoding="utf-8"))
    mapping = data["planning"]
    for key in where[:-1]:
        mapping = mapping[key]
    mapping[where[-1]] = value
    path = tmp_path / "planning.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    with pytest.raises(ConfigError) as raised:
        load_settings(PlanningSettings, path)
    message = str(raised.value)
    assert message.startswith(f"{path}: planning.{'.'.join(where)}: ")
    assert fragment in message


def test_the_ik_time_budget_is_bounded():
    with pytest.raises(ValueError, match=r"time_budget_s\n.*less than or equal to 600"):
        IKSettings(time_budget_s=601.0)


def test_the_shipped_planning_values_lie_in_their_ranges():
    settings = load_settings(PlanningSettings)
    assert settings.collision.capsule_piece_length_m == 0.02
    assert settings.transit.check_step_deg == 1.0
    assert settings.timing.rate_for("panda_shear") == 1000.0


@pytest.mark.parametrize(
    "section, old, new",
    [
        ("candidates", "search_time_budget_s", "max_samples_checked"),
        ("transit", "rrt_time_budget_s", "rrt_max_checks"),
        ("transit", "simplify_time_s", "simplify_max_checks"),
    ],
)
def test_a_time_budget_gave_way_to_a_count(tmp_path, section, old, new):
    path = tmp_path / "planning.yaml"
    path.write_text(f"version: 1\nplanning:\n  {section}:\n    {old}: 0.1\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=f"{old} was renamed {new}"):
        load_settings(PlanningSettings, path)
