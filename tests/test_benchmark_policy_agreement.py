"""benchmarks/policy_agreement.py: the figures, on DRACO's objective's own fixed point."""

from __future__ import annotations

import numpy as np
from _loader import load_module

from gdgr_bench.domains import make_domain
from gdgr_bench.suites.standard import MINIGRID_AURA_GOALS


def test_the_fixed_point_follows_the_actor_and_is_at_distance_zero_from_itself(capsys):
    script = load_module("benchmarks/policy_agreement.py")
    domain = make_domain({"family": "minigrid"})
    tables = {
        name: script.pg_entropy_fixed_point(domain, domain.validate_goal(name), 0.9, 0.2)
        for name in MINIGRID_AURA_GOALS
    }

    def probs(name, steps):
        states = np.array([domain.step_state(s) for s in steps])
        return tables[name][states[:, 0], states[:, 1], states[:, 2]]

    routes = {
        name: [domain.generate_trajectory(domain.validate_goal(name), 0.0, s).steps for s in (1, 2)]
        for name in MINIGRID_AURA_GOALS
    }
    agree, optimal, entropy = script.route_figures(domain, "7x7", routes["7x7"], probs)
    # Its most likely action is the actor's (a shortest-path one), yet it
    # stays nearly as unsure as it may be (log 3 = 1.10 nats).
    assert agree == 1.0
    assert 1 / 3 < optimal < 0.8
    assert 0.8 < entropy < np.log(3)
    script.print_distance_to(routes, probs, probs, "itself")
    mean_row = capsys.readouterr().out.strip().splitlines()[-1].split()
    assert mean_row[0] == "mean" and [float(v) for v in mean_row[1:]] == [0.0, 0.0]
