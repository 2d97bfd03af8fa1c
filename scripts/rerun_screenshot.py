"""A picture of a Rerun recording (docs/rerun-demo.png): the viewer started headless, the
recording opened, the time cursor put at ``--time-s`` of sim_time, a screenshot saved.

    .venv/bin/python scripts/rerun_screenshot.py demo.rrd docs/rerun-demo.png --time-s 60

Needs the extra 'rerun'; without a GPU the viewer renders on the CPU (Mesa's llvmpipe:
apt-get install mesa-vulkan-drivers). Prints what the viewer logged at warning level or
above (a view that cannot show an entity says so there).
"""

import argparse
import sys
import time
from pathlib import Path


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("recording", type=Path)
    p.add_argument("picture", type=Path)
    p.add_argument("--time-s", type=float, default=None, help="sim_time of the picture")
    p.add_argument("--port", type=int, default=9877)
    p.add_argument("--settle-s", type=float, default=5.0, help="wait before the screenshot")
    args = p.parse_args()
    import rerun as rr

    viewer = rr.Viewer.spawn(headless=True, port=args.port, hide_welcome_screen=True)
    try:
        viewer.open(str(args.recording.resolve()))
        time.sleep(args.settle_s)
        if args.time_s is not None:
            viewer.set_time("sim_time", duration=args.time_s, play_state="paused")
            time.sleep(args.settle_s)
        viewer.save_screenshot(str(args.picture.resolve()))
        for entry in viewer.get_logs():
            if str(getattr(entry, "level", "")).upper() in ("WARN", "WARNING", "ERROR"):
                print(entry)
    finally:
        viewer.quit()
    print(f"saved {args.picture}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
