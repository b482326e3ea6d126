"""benchmarks/learner-variants/: every measured variant (docs/learning.md) still loads, and its skill checks."""

from __future__ import annotations

from pathlib import Path

import pytest

import icarus_lang
from icarus_lang.freeway.world import FreewayWorld
from icarus_lang.settings import load_settings

ROOT = Path(__file__).resolve().parent.parent
VARIANTS = ROOT / "benchmarks" / "learner-variants"


@pytest.mark.parametrize("config", sorted(VARIANTS.glob("*.toml")), ids=lambda p: p.name)
def test_a_variant_config_loads_and_its_plans_check(config):
    experiment = load_settings(config).experiment
    vocabulary = FreewayWorld().vocabulary
    for plan in {experiment.plan, experiment.flexible_plan}:
        assert (ROOT / plan).is_file(), plan
        icarus_lang.load(ROOT / plan, vocabulary)


def test_every_variant_skill_is_the_plan_of_a_config():
    configs = " ".join(p.read_text() for p in VARIANTS.glob("*.toml"))
    for skill in VARIANTS.glob("*.icarus"):
        assert f"benchmarks/learner-variants/{skill.name}" in configs, skill.name
