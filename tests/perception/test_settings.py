import pytest

from prunebot.errors import ConfigError
from prunebot.perception.settings import (
    PerceptionSettings,
    default_settings_path,
    load_perception_settings,
)


def test_shipped_file_equals_defaults():
    assert load_perception_settings() == PerceptionSettings()
    assert default_settings_path().name == "perception.yaml"


def test_unknown_and_bad_values_are_errors(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text("connections:\n  n: 0\n")
    with pytest.raises(ConfigError, match="connections.n"):
        load_perception_settings(path)
    path.write_text("pruning:\n  policy: cane\n")
    with pytest.raises(ConfigError, match="pruning.policy"):
        load_perception_settings(path)
    path.write_text("score_thresholds:\n  trunk: 0.3\n")
    with pytest.raises(ConfigError, match="unknown key 'score_thresholds.trunk'"):
        load_perception_settings(path)
