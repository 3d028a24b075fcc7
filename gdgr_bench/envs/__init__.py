"""GDGR environments: the Gymnasium observer env and the PettingZoo actor+observer env.

Observer env ids are registered from one table (Gymnasium's habit), on
``import gdgr_bench``.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

__all__ = ["OBSERVER_ENV_IDS", "register_envs"]

#: env id -> default kwargs of :class:`gdgr_bench.envs.observer.ObserverEnv`.
#: ``family`` ties an id to its domain: ``GDGR-PointMaze-v0`` refuses a MiniGrid suite.
OBSERVER_ENV_IDS: dict[str, dict[str, object]] = {
    "GDGR-MiniGrid-v0": {"suite": "gdgr/minigrid-aura-v0", "family": "minigrid"},
    "GDGR-PointMaze-v0": {"suite": "gdgr/pointmaze-aura-v0", "family": "pointmaze"},
    # The same problems on the paper's authors' Four-Rooms (GREnvs' map). Not
    # "GDGR-PointMaze-v1": Gymnasium would call v0 out of date, and v0 stays.
    "GDGR-PointMaze-GREnvs-v0": {"suite": "gdgr/pointmaze-aura-v1", "family": "pointmaze"},
    "GDGR-PandaReach-v0": {"suite": "gdgr/panda-reach-aura-v0", "family": "panda-reach"},
}


def register_envs() -> None:
    """Register every observer env id (idempotent)."""
    for env_id, kwargs in OBSERVER_ENV_IDS.items():
        if env_id not in registry:
            register(
                id=env_id,
                entry_point="gdgr_bench.envs.observer:ObserverEnv",
                kwargs=dict(kwargs),
                disable_env_checker=False,
            )
