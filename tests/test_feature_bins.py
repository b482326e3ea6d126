"""Binned features (``feature_bins``): each normalised feature coded one-hot into bins of standard deviations."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from test_learning_rules import commit_options

from icarus_lang import checkpoint
from icarus_lang.display import coefficients_table, value_formula
from icarus_lang.errors import ConfigError
from icarus_lang.freeway.features import FEATURES
from icarus_lang.freeway.params import FreewaySettings
from icarus_lang.freeway.train import Training
from icarus_lang.learning import SharshaSettings
from icarus_lang.learning.values import ValueFunction
from icarus_lang.models import load_model, save_model
from icarus_lang.rewards import load_reward
from icarus_lang.settings import load_settings

ROOT = Path(__file__).resolve().parent.parent
EDGES = (-2.0, -1.0, 0.0, 1.0, 2.0)
BINNED = dataclasses.replace(SharshaSettings(), feature_bins=EDGES)


def observed(rows, bins=EDGES) -> ValueFunction:
    vf = ValueFunction("P", ["bias", "a", "b", "flat"], bins)
    for row in rows:
        vf.observe(row)
    return vf


def test_each_feature_becomes_the_indicator_of_its_bin_as_numpy_digitizes_it():
    rng = np.random.default_rng(0)
    rows = np.column_stack([np.ones(64), rng.normal(5, 3, 64), rng.exponential(2, 64), np.full(64, 7.0)])
    vf = observed(rows.tolist())
    assert vf.width == 1 + 3 * 6 and len(vf.weights) == vf.width
    terms = vf.terms()
    assert len(terms) == vf.width and terms[0] == ("bias", 0)
    assert terms[1] == ("a < -2", 1) and terms[8] == ("b in [-2, -1)", 2) and terms[-1] == ("flat >= 2", 3)
    mean, std = rows.mean(axis=0), rows.std(axis=0)
    for x in rows[:20]:
        coded = vf.normalise(list(x), clip=5.0)
        z = np.clip((x[1:3] - mean[1:3]) / std[1:3], -5, 5)
        expected = [1.0]
        for bin_ in np.digitize(z, EDGES):  # edges[i-1] <= z < edges[i]
            expected += [1.0 if i == bin_ else 0.0 for i in range(6)]
        expected += [0.0] * 6  # "flat" has not varied: no bin, so it adds nothing, as unbinned
        assert coded == pytest.approx(expected)


def test_a_feature_not_yet_bound_is_taken_at_its_mean():
    rows = [[1.0, float(i), float(i * i), 7.0] for i in range(64)]
    vf = observed(rows)
    coded = vf.normalise([1.0, 0.0, 0.0, 7.0], clip=5.0, unknown=2)  # b and flat unknown
    assert coded[1 + 6:1 + 12] == [0, 0, 0, 1, 0, 0]  # b at its mean: the bin [0, 1)
    assert coded[1:7] == [0, 1, 0, 0, 0, 0]  # a = 0 is 1.7 standard deviations below its mean 31.5


def test_settings_and_config_files_check_the_edges(tmp_path):
    assert BINNED.check() is None
    assert "increasing" in dataclasses.replace(BINNED, feature_bins=(1.0, 0.0)).check()
    assert "increasing" in dataclasses.replace(BINNED, feature_bins=(0.0, 0.0)).check()  # strictly
    assert dataclasses.replace(BINNED, feature_bins=tuple(map(float, range(64)))).check() is None  # 64: the most
    assert "normalize" in dataclasses.replace(BINNED, normalize=False).check()
    good = tmp_path / "good.toml"
    good.write_text("[learner]\nfeature_bins = [-1, 0, 1.5]\n")
    assert load_settings(good).learner.feature_bins == (-1.0, 0.0, 1.5)
    for text, expected in [('feature_bins = "wide"', "expected an array"),
                           ("feature_bins = [0, true]", "feature_bins[1]"),
                           ("feature_bins = [2, 1]", "increasing"),
                           (f"feature_bins = {list(range(65))}", "at most 64")]:
        bad = tmp_path / "bad.toml"
        bad.write_text(f"[learner]\n{text}\n")
        with pytest.raises(ConfigError, match=r"feature_bins") as error:
            load_settings(bad)
        assert expected in str(error.value)


def test_settings_as_a_file_holds_them_build_back_to_the_same_settings():
    from icarus_lang.config import as_json, build

    settings = dataclasses.replace(BINNED, gamma=0.95, epsilon=dataclasses.replace(BINNED.epsilon, shape="exponential"))
    stored = as_json(settings)
    assert stored == json.loads(json.dumps(stored)) and stored["feature_bins"] == list(EDGES)
    assert build(SharshaSettings, stored, "model.json") == settings
    assert build(FreewaySettings, as_json(FreewaySettings()), "model.json") == FreewaySettings()


def trained(cycles: int = 800, learner: SharshaSettings = BINNED) -> Training:
    reward = load_reward("rewards/crowd-hater.toml", FEATURES)
    training = Training("plans/drive.icarus", reward=reward, freeway=FreewaySettings().with_density("high"),
                        learner=learner, seed=2, cycles=cycles, diagnostics=None)
    for _ in range(cycles):
        training.step()
    return training


def test_a_binned_model_saves_loads_and_shows_its_bins(tmp_path):
    training = trained()
    functions = training.learner.functions
    assert all(vf.bins == EDGES and len(vf.weights) == vf.width for vf in functions.values())
    assert any(any(w for w in vf.weights[1:]) for vf in functions.values())  # bins learned, not only biases
    path, saved = tmp_path / "model.json", training.model()  # its traces folded into the weights
    save_model(saved, path)
    model = load_model(path, "plans/drive.icarus")
    assert model.learner.feature_bins == EDGES and model.functions.keys() == functions.keys()
    for key, vf in saved.functions.items():
        loaded = model.functions[key]
        assert loaded.bins == EDGES and loaded.weights == vf.weights
        std = vf.std()
        for shift in (-2.5, -0.5, 0.3, 1.7):  # in every bin, not only the mean's
            raw = [1.0] + [m + shift * sd for m, sd in zip(vf.mean[1:], std[1:])]
            assert loaded.normalise(raw, 5.0) == vf.normalise(raw, 5.0)
    table = coefficients_table(training.drive.program, model.functions).columns[0]._cells
    assert any("in [-1, 0)" in str(cell) for cell in table) and any(">= 2" in str(cell) for cell in table)

    data = json.loads(path.read_text())
    key = next(k for k, vf in data["value_functions"].items() if len(vf["features"]) > 1)
    data["value_functions"][key]["bins"] = [0, 0]
    path.write_text(json.dumps(data))
    with pytest.raises(ConfigError, match="increasing"):
        load_model(path, "plans/drive.icarus")
    data["value_functions"][key]["bins"] = [0]  # fewer bins than its weights were coded for
    path.write_text(json.dumps(data))
    with pytest.raises(ConfigError, match="differ in length"):
        load_model(path, "plans/drive.icarus")


def test_a_binned_run_resumed_from_its_checkpoint_is_the_run_never_stopped():
    reward, freeway = load_reward("rewards/crowd-hater.toml", FEATURES), FreewaySettings().with_density("high")
    ident = checkpoint.identity("plans/drive.icarus", reward, freeway, BINNED, 2)

    def run(state=None, stop=1_200):
        training = Training("plans/drive.icarus", reward=reward, freeway=freeway, learner=BINNED, seed=2,
                            cycles=1_200, state=state, diagnostics=None)
        while training.cycle < stop:
            training.step()
        return training

    whole = run()
    half = json.loads(json.dumps(checkpoint.capture(run(stop=600), ident)))  # as a checkpoint file holds it
    assert any(saved["bins"] == list(EDGES) for saved in half["learner"]["functions"].values())
    resumed = run(state=half)
    assert resumed.model().to_json() == whole.model().to_json()


def test_other_bins_start_the_binned_values_again_and_keep_a_bias_alone():
    bias_alone = dataclasses.replace(BINNED, state_features=False)  # with state features no bias is alone
    model = trained(learner=bias_alone).model()
    alone = {key: vf.weights for key, vf in model.functions.items() if len(vf.names) == 1}
    binned = {key for key, vf in model.functions.items() if len(vf.names) > 1}
    assert alone and binned
    frozen = dataclasses.replace(bias_alone, feature_bins=(0.0,), learn=False)  # nothing learned: what is kept shows
    training = Training("plans/drive.icarus", reward=load_reward("rewards/crowd-hater.toml", FEATURES),
                        freeway=FreewaySettings().with_density("high"), learner=frozen, seed=2,
                        cycles=model.cycles + 400, resume=model, diagnostics=None)
    for _ in range(400):
        training.step()
    met = training.learner.encoder._paths.values()
    kept = [vf for vf in met if vf.key in alone]
    assert kept and all(vf.weights == alone[vf.key] and vf.bins == (0.0,) for vf in kept)
    again = [vf for vf in met if vf.key in binned]
    assert again and all(vf.bins == (0.0,) and vf.weights == [0.0] * vf.width for vf in again)


def test_resuming_with_other_bins_warns_that_the_values_start_again(tmp_path):
    from test_cli import icarus

    config, model = tmp_path / "bins.toml", tmp_path / "m.json"
    config.write_text("[learner]\nfeature_bins = [-1, 1]\n")
    common = ["train", "plans/drive.icarus", "--reward", "rewards/safe.toml", "--window", "100", "--out", str(model)]
    first = icarus(*common, "--iterations", "300", "--config", str(config), cwd=ROOT)
    assert first.returncode == 0, first.stderr
    same = icarus(*common, "--iterations", "400", "--resume", str(model), cwd=ROOT)  # the model's bins kept
    assert same.returncode == 0 and "start again at zero" not in same.stderr
    config.write_text("[learner]\nfeature_bins = [0]\n")
    other = icarus(*common, "--iterations", "500", "--resume", str(model), "--config", str(config), cwd=ROOT)
    assert other.returncode == 0, other.stderr
    assert "trained with feature_bins = [-1.0, 1.0], the learner now has [0.0]: they start again at zero" in \
        " ".join(other.stderr.split())
    assert json.loads(model.read_text())["learner"]["feature_bins"] == [0.0]


@pytest.mark.parametrize("normalize", [True, False])
def test_commit_values_a_callee_with_its_unbound_variables_at_their_mean(normalize):
    """Binned: ?y and ?z, not bound before investigation, fall in the bin of 0; unnormalised, they count 0."""
    edges = (-1.0, 0.0, 1.0)
    settings = SharshaSettings(exploration="greedy", normalize=normalize, clip=100.0, learn=False,
                               feature_bins=edges if normalize else ())
    _, offered, subs, stats = commit_options(settings, lambda vf, rng: rng.normal(size=vf.width).tolist())
    for (candidate, value), vf, rows in zip(offered, subs, stats):
        (x,) = candidate.args
        w = vf.weights
        if normalize:
            z = (x - rows[:, 1].mean()) / rows[:, 1].std()
            k = len(edges) + 1
            zero = int(np.digitize(0.0, edges))  # the bin of a feature at its mean
            expected = w[0] + w[1 + int(np.digitize(z, edges))] + w[1 + k + zero] + w[1 + 2 * k + zero]
        else:
            expected = w[0] + w[1] * x  # ?y and ?z count 0
        assert value == pytest.approx(expected, rel=1e-9)


def test_a_model_file_with_bins_it_cannot_use_is_refused(tmp_path):
    path = tmp_path / "model.json"
    save_model(trained(300).model(), path)
    data = json.loads(path.read_text())
    for change, expected in [(lambda d: d["learner"].update(normalize=False), "need normalize on"),
                             (lambda d: d["learner"].update(feature_bins=[1, 0]), "increasing"),
                             (lambda d: next(iter(d["value_functions"].values())).update(bins="012"), "list of numbers"),
                             (lambda d: next(iter(d["value_functions"].values())).update(bins=[True]), "list of numbers"),
                             (lambda d: next(iter(d["value_functions"].values())).update(bins=[10**400]), "malformed")]:
        broken = json.loads(json.dumps(data))
        change(broken)
        path.write_text(json.dumps(broken))
        with pytest.raises(ConfigError, match=expected):
            load_model(path, "plans/drive.icarus")


def test_the_value_formula_names_each_bin():
    vf = observed([[1.0, float(i), float(i % 7), 7.0] for i in range(64)])
    vf.weights = [0.5] + [0.0] * (vf.width - 1)
    vf.weights[1 + 6 + 3] = -2.0  # b in [0, 1)
    assert value_formula(vf) == "0.5 - 2 [b in [0, 1)] ..."  # the zero weights not shown
