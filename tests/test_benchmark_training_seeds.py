"""benchmarks/gc_aura_training_seeds.py's TRPO options, shared with draco_training_seeds.py."""

from __future__ import annotations

import argparse

import pytest
from _loader import load_module
from gdgr_bench.baselines.trpo import TRPOConfig


def test_trpo_options_keep_their_types_and_name_the_folder():
    script = load_module("benchmarks/gc_aura_training_seeds.py")
    parser = argparse.ArgumentParser()
    script.add_trpo_options(parser)
    args = parser.parse_args(["--batch-episodes", "40", "--entropy-coeff", "0.2"])
    trpo, suffix = script.trpo_from_options(TRPOConfig(), args)
    assert trpo.batch_episodes == 40 and isinstance(trpo.batch_episodes, int)
    assert trpo.entropy_coeff == 0.2 and trpo.gamma == TRPOConfig().gamma
    assert suffix == "-ent0.2-batch40"
    with pytest.raises(SystemExit):  # an episode count is a whole number
        parser.parse_args(["--batch-episodes", "40.5"])
