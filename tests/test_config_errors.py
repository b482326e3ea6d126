"""Reward tables and settings files: every bad input is a ConfigError naming the key, with a hint where one helps."""

from __future__ import annotations

import pytest
from test_cli import icarus

from icarus_lang import ConfigError
from icarus_lang.freeway.features import FEATURES
from icarus_lang.rewards import load_reward
from icarus_lang.settings import load_settings


def freeway_settings(path):
    return load_settings(path, ("freeway",)).freeway_at()


def error_of(load, tmp_path, text: str) -> ConfigError:
    """The error of ``load(path)`` for a file holding ``text``; it must name the file."""
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as raised:
        load(path)
    assert raised.value.file == str(path)
    return raised.value


def reward_error(tmp_path, text: str) -> ConfigError:
    return error_of(lambda path: load_reward(path, FEATURES), tmp_path, text)


@pytest.mark.parametrize("digits", [309, 400, 4000])
def test_an_integer_weight_too_large_for_a_float_is_not_a_number(tmp_path, digits):
    # 309 digits used to raise OverflowError out of math.isfinite.
    error = reward_error(tmp_path, f"[weights]\ncutoff = {'9' * digits}\n")
    assert error.key == "weights.cutoff"
    assert error.expected == f"expected a finite number, not an integer of about {digits:,} digits"


def test_an_integer_weight_just_inside_the_float_range_is_accepted(tmp_path):
    path = tmp_path / "ok.toml"
    path.write_text(f"[weights]\ncutoff = {10**308}\n")
    assert load_reward(path, FEATURES).weights == {"cutoff": 1e308}


def test_an_integer_past_pythons_digit_limit_is_invalid_toml(tmp_path):
    error = reward_error(tmp_path, f"[weights]\ncutoff = {'9' * 5000}\n")
    assert error.expected.startswith("not valid TOML") and len(str(error)) < 200


def test_deeply_nested_toml_is_invalid_toml_not_a_recursion_error(tmp_path):
    error = reward_error(tmp_path, "x = " + "[" * 5000 + "]" * 5000 + "\n")
    assert error.expected == "not valid TOML: arrays or tables nested too deeply"


@pytest.mark.parametrize("key, meant", [("nearby_cars", "nearby-cars"), ("speed_deviation", "speed-deviation"),
                                        ("Tti-Ahead", "tti-ahead"), ("tti-ahaed", "tti-ahead")])
def test_a_misspelt_feature_gets_a_did_you_mean(tmp_path, key, meant):
    assert meant in FEATURES
    error = reward_error(tmp_path, f"[weights]\n{key} = 1.0\n")
    assert error.key == f"weights.{key}"
    assert error.expected.startswith("unknown reward feature; the features are being-passed, ")
    assert error.expected.endswith(f"; did you mean {meant}?")


def test_a_misspelt_feature_with_a_bad_value_reports_both(tmp_path):
    error = reward_error(tmp_path, '[weights]\nnearby_cars = "lots"\n')
    assert error.expected.endswith("; did you mean nearby-cars? (and its value: expected a finite number, not 'lots')")


def test_a_long_string_value_is_cut_in_the_message(tmp_path):
    error = reward_error(tmp_path, f'[weights]\ncutoff = "{"x" * 10_000}"\n')
    assert len(error.expected) < 120 and error.expected.endswith("...")


@pytest.mark.parametrize("value, expected", [
    (str(2**63), "expected an integer between -2**63 and 2**63 - 1, not 9223372036854775808"),
    ("9" * 400, "expected an integer between -2**63 and 2**63 - 1, not an integer of about 400 digits"),
])
def test_an_integer_setting_must_fit_64_bits(tmp_path, value, expected):
    path = tmp_path / "freeway.toml"
    path.write_text(f"[freeway]\nlanes = {value}\n")
    with pytest.raises(ConfigError) as raised:
        freeway_settings(path)
    assert raised.value.key == "freeway.lanes" and raised.value.expected == expected


def test_a_huge_float_setting_is_not_finite(tmp_path):
    path = tmp_path / "freeway.toml"
    path.write_text(f"[freeway]\ndensity = {'9' * 400}\n")
    with pytest.raises(ConfigError, match="freeway.density: expected a finite number, not an integer of about 400"):
        freeway_settings(path)


def test_a_table_that_is_not_utf8_says_so(tmp_path):
    # UnicodeDecodeError is a ValueError: it must not be reported as an over-long integer.
    path = tmp_path / "bin.toml"
    path.write_bytes(b"[weights]\ncutoff = 1 # \xff\n")
    with pytest.raises(ConfigError) as raised:
        load_reward(path, FEATURES)
    assert raised.value.expected == "not a text file (not UTF-8)"


def settings_error(tmp_path, text: str, tables=("freeway", "learner", "experiment")) -> ConfigError:
    return error_of(lambda path: load_settings(path, tables), tmp_path, text)


def test_one_file_is_read_once_for_the_world_the_learner_and_the_experiment(tmp_path):
    path = tmp_path / "study.toml"
    path.write_text("[freeway]\ndensity = 12\n[freeway.idm]\ntime_headway = 1.2\n[learner]\ngamma = 0.5\n"
                    '[experiment]\nruns = 3\ndrivers = ["safe"]\n')
    settings = load_settings(path)
    assert (settings.freeway.density, settings.freeway.idm.time_headway) == (12.0, 1.2)
    assert settings.freeway_at("high").density == 25.0 and settings.freeway_at("high").idm.time_headway == 1.2
    assert settings.learner.gamma == 0.5 and settings.learner_keys == ("gamma",)
    experiment = settings.experiment
    assert (experiment.runs, experiment.drivers, experiment.config) == (3, ("safe",), str(path))
    assert {job.config for job in settings.experiment.jobs()} == {str(path)}  # every run reads the same file


def test_a_freeway_table_names_its_density_as_the_command_line_does(tmp_path):
    path = tmp_path / "high.toml"
    path.write_text('[freeway]\ndensity = "high"\n')
    assert load_settings(path).freeway.density == load_settings(None).freeway_at("high").density


def test_a_preferred_option_no_choice_point_has_is_refused_before_any_run(tmp_path):
    from test_cli import ROOT

    result = icarus("experiment", "--policies", "first,prefer-9", "--drivers", "safe", "--runs", "1", "--cycles",
                    "100", "--out", str(tmp_path / "out"), cwd=ROOT)
    assert result.returncode == 2 and "prefer-9: the skill's choice points have at most 4 options" in result.stderr
    assert not (tmp_path / "out").exists()


def test_experiment_densities_are_checked_before_any_run(tmp_path):
    result = icarus("experiment", "--densities", "low,medium", "--runs", "1", "--cycles", "100", "--out",
                    str(tmp_path / "out"), cwd=tmp_path)
    assert result.returncode == 1 and "--densities: expected low or high" in result.stderr, result.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("text, tables, key, expected", [
    ("[learner]\ngamma = 0.5\n", ("freeway",), "learner", "unknown table; expected [freeway]"),
    ("[experiment]\nruns = 3\n", ("freeway", "learner"), "experiment",
     "unknown table; expected [freeway] and [learner]"),
    ("density = 12\n", ("freeway",), "density", "unknown table; expected [freeway]"),
    ("[freeway]\nlanes = 4\n", ("freeway",), "freeway.lanes", "the freeway world has 3 lanes"),
    ("[learner]\ngama = 0.5\n", ("freeway", "learner"), "learner.gama", "unknown setting; expected one of alpha, "),
    ("learner = 3\n", ("freeway", "learner"), "learner", "expected a table"),
    ("experiment = 3\n", ("experiment",), "experiment", "expected a table"),
    ('[experiment]\nconfig = "other.toml"\n', ("experiment",), "experiment.config",
     "the runs read this file's own [freeway] and [learner] tables: put them here instead"),
    ('[experiment]\npolicies = ["best"]\n', ("experiment",), "experiment.policies", "unknown fixed policy 'best'"),
    ('[experiment]\ndensities = ["low", "hihg"]\n', ("experiment",), "experiment.densities",
     "expected low or high or cars per mile per lane, not 'hihg'"),
    ('[experiment]\nroad_rage_density = "90"\n', ("experiment",), "experiment.road_rage_density",
     "expected a density above 0 and at most 60"),
    ('[learner]\nalpha = "0.1"\n', ("learner",), "learner.alpha",
     "expected a number or a table such as { start = 0.03, end = 0.003, cycles = 32000, shape = \"linear\" }, "
     "not '0.1'"),
    ("[learner]\nalpha = nan\n", ("learner",), "learner.alpha", "expected a finite number, not nan"),
    ("[freeway]\nidm = 3\n", ("freeway",), "freeway.idm", "expected a table such as { accel = "),
    ("[learner]\ngamma = true\n", ("learner",), "learner.gamma", "expected a finite number, not true"),
    ('[freeway]\ndensity = "hi"\n', ("freeway",), "freeway.density", "expected low or high or cars per mile"),
])
def test_a_settings_file_names_the_file_the_key_and_what_was_expected(tmp_path, text, tables, key, expected):
    error = settings_error(tmp_path, text, tables)
    assert error.key == key and error.expected.startswith(expected), error
