#!/usr/bin/env python3
"""Fly the door task: frames -> OpenCV vision -> state and reward -> learner -> offboard step.

In the style of MAVSDK's async examples. Over MAVSDK (a PX4 vehicle or the m100-sitl)::

    .venv/bin/python scripts/fly_door.py --connect udpin://0.0.0.0:14540 --episodes 3

In-process, in simulated time (the spec's default scenes)::

    .venv/bin/python scripts/fly_door.py --in-process --episodes 20 --learner pfcbg

``--help`` lists the options (camera URL, learner, seed, altitude, persistence). The
installed command ``pfcbg-fly door ...`` is the same.
"""

import asyncio
import sys

from mission.fly import fly_task
from pfcbg.states import Task


async def run() -> int:
    return await fly_task(Task.DOOR, sys.argv[1:])


if __name__ == "__main__":
    sys.exit(asyncio.run(run()))
