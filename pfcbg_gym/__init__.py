"""The paper's three tasks as Gymnasium environments (docs/gym.md).

    import gymnasium
    import pfcbg_gym  # registers pfcbg_uav/Window-v0, pfcbg_uav/Door-v0, pfcbg_uav/Obstacle-v0

    env = gymnasium.make("pfcbg_uav/Window-v0", obs_type="image", render_mode="rgb_array")
    # or, without the import: gymnasium.make("pfcbg_gym:pfcbg_uav/Window-v0", ...)

Gymnasium 1.x loads no plugins through package entry points (0.26-0.29 did: 1.0 removed it),
so the environments are registered by importing this package; the ``module:id`` form of
``gymnasium.make`` imports it by itself.

This package sits above ``mission`` beside ``evaluation`` (README.md, "Layers"): it drives
the mission's platforms and episode steps and is imported by neither.
"""

from gymnasium.envs.registration import register, registry

from pfcbg_gym.env import PfcbgUavEnv
from pfcbg_gym.errors import (
    DriverError,
    EnvArgumentError,
    EnvStateError,
    EnvTypeError,
    EpisodeStartError,
    GymEnvError,
)
from pfcbg_gym.observations import ACTIONS, ObsType, RewardType, measure_names, task_states

NAMESPACE = "pfcbg_uav"
ENV_IDS = {
    "window": f"{NAMESPACE}/Window-v0",
    "door": f"{NAMESPACE}/Door-v0",
    "obstacle": f"{NAMESPACE}/Obstacle-v0",
}


def _register() -> None:
    # The environment ends its episodes itself (the decision budget, max_decisions):
    # no TimeLimit wrapper on top.
    for task, env_id in ENV_IDS.items():
        if env_id not in registry:
            register(id=env_id, entry_point="pfcbg_gym.env:PfcbgUavEnv", kwargs={"task": task})


_register()

__all__ = [
    "ACTIONS",
    "ENV_IDS",
    "DriverError",
    "EnvArgumentError",
    "EnvStateError",
    "EnvTypeError",
    "EpisodeStartError",
    "GymEnvError",
    "ObsType",
    "PfcbgUavEnv",
    "RewardType",
    "measure_names",
    "task_states",
]
