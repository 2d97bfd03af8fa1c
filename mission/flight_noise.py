"""The seeded noise model of the in-process platform: what a flight over MAVSDK adds by nature.

Over MAVSDK a command reaches the vehicle when it does: the SITL applies a setpoint between
its physics chunks (every 0.02 s of simulated time), after the mission has taken the frame,
run the vision and the learner (wall time, which a speed factor F turns into F times as much
simulated time) and MAVSDK has sent it. In simulated time these are small whole numbers of
chunks that vary from command to command. The in-process platform draws them from this
model, seeded by the episode's seed, so that it flies what a MAVSDK flight flies and stays
reproducible; ``None`` (``mission.inprocess.DETERMINISTIC``) flies every command at once.

A delay is a distribution over whole samples (``mission.settle.SAMPLE_HZ``: one sample is
one SITL chunk): ``probabilities[k]`` is the chance of k samples. Kinds:

- ``decision``: from the frame to the sample on whose arrival the next step's command is
  sent, which times the step (the frame's transfer and decoding, the vision, the
  learner's choice);
- ``stereo_decision``: the same after a stereo frame (two frames fetched and decoded, the
  stereo matching: several times the mono one's work);
- ``command``: from the sample on which the mission sends a setpoint (a step's start, its
  end) to the vehicle applying it. A step's start and end are sent alike, so a step lasts
  ``duration_s`` plus the end's delay minus the start's: on average the spec's step;
- ``acknowledged``: a command the mission waits for the vehicle to acknowledge (arm,
  take-off, offboard), from sending it to the next command.

The sizes are measured (evaluation.path_agreement, docs/mission.md, "The two paths agree").
"""

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from mission.errors import MissionConfigError

# Mixed into the episode's seed so that the noise is not the simulator's own random stream.
_NOISE_SEED_SALT = 0x5E77_1E


def _check_probabilities(name: str, probabilities: tuple[float, ...]) -> None:
    if not isinstance(probabilities, tuple) or not probabilities:
        raise MissionConfigError(f"FlightNoise.{name} must be a non-empty tuple of probabilities")
    for p in probabilities:
        if isinstance(p, bool) or not isinstance(p, int | float) or not (0.0 <= p <= 1.0):
            raise MissionConfigError(f"FlightNoise.{name}: {p!r} is not a probability")
    if not math.isclose(sum(probabilities), 1.0, abs_tol=1e-6):
        raise MissionConfigError(f"FlightNoise.{name} must add up to 1, got {sum(probabilities)}")


def by_samples(probability: Mapping[int, float]) -> tuple[float, ...]:
    """A delay distribution from {samples: probability} (the rest 0), as FlightNoise takes it."""
    if not probability or min(probability) < 0:
        raise MissionConfigError(
            f"by_samples needs delays of 0 or more samples, got {probability!r}"
        )
    return tuple(float(probability.get(k, 0.0)) for k in range(max(probability) + 1))


@dataclass(frozen=True, slots=True)
class FlightNoise:
    """Delay distributions (probability of 0, 1, 2, ... samples) by kind of command."""

    decision: tuple[float, ...] = (1.0,)
    stereo_decision: tuple[float, ...] = (1.0,)
    command: tuple[float, ...] = (1.0,)
    acknowledged: tuple[float, ...] = (1.0,)
    kinds: tuple[str, ...] = field(
        default=("decision", "stereo_decision", "command", "acknowledged"),
        init=False,
        repr=False,
    )

    def __post_init__(self) -> None:
        for name in self.kinds:
            _check_probabilities(name, getattr(self, name))

    def mean_samples(self, kind: str) -> float:
        return sum(k * p for k, p in enumerate(self._of(kind)))

    def _of(self, kind: str) -> tuple[float, ...]:
        if kind not in self.kinds:
            raise MissionConfigError(f"FlightNoise: no delay of kind {kind!r}")
        probabilities: tuple[float, ...] = getattr(self, kind)
        return probabilities

    def draws(self, seed: int) -> "NoiseDraws":
        """The delays of one episode, drawn from ``seed``."""
        return NoiseDraws(self, seed)


class NoiseDraws:
    """One episode's delays: each call draws the next one of its kind (seeded)."""

    def __init__(self, noise: FlightNoise, seed: int) -> None:
        self._noise = noise
        self._rng = np.random.default_rng([_NOISE_SEED_SALT, int(seed) & 0xFFFF_FFFF])
        self._cumulative = {
            kind: np.cumsum(np.asarray(noise._of(kind), dtype=float)) for kind in noise.kinds
        }

    def delay_samples(self, kind: str) -> int:
        cumulative = self._cumulative.get(kind)
        if cumulative is None:
            raise MissionConfigError(f"FlightNoise: no delay of kind {kind!r}")
        k = int(np.searchsorted(cumulative, self._rng.random(), side="right"))
        return min(k, len(cumulative) - 1)


# No delay at all: every command takes effect on the sample it is sent on.
NO_DELAYS = FlightNoise()

# On by default for experiments (mission.inprocess.InProcessConfig): measured over MAVSDK
# against the SITL in the same process at a speed factor of 4 (docs/mission.md, "The two
# paths agree"; 128 window and 38 obstacle steps of the oracle, scenes 0..19 and 0..9):
# the step's command went out 3 samples after a mono frame in 72 % of the steps (1-7), 5-15
# after a stereo pair (7 the most common); a setpoint took effect on the sample it was sent
# on in 94 % of 360 commands, one sample later in 5 %; the take-off's two acknowledged
# commands took about 3 samples between them.
DEFAULT_FLIGHT_NOISE = FlightNoise(
    decision=by_samples({1: 0.01, 2: 0.07, 3: 0.72, 4: 0.16, 5: 0.02, 6: 0.01, 7: 0.01}),
    stereo_decision=by_samples(
        {5: 0.08, 6: 0.16, 7: 0.29, 8: 0.18, 9: 0.03, 10: 0.16, 11: 0.05, 15: 0.05}
    ),
    command=by_samples({0: 0.94, 1: 0.05, 2: 0.005, 4: 0.005}),
    acknowledged=by_samples({1: 0.5, 2: 0.5}),
)
