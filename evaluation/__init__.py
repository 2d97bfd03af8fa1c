"""The evaluation layer, above everything else: the vision scored against the geometry.

- ``evaluation.ground_truth_measures``: sim_camera's geometric ground truth as the task
  contract's measures (pfcbg.measures).
- ``evaluation.demo``: the demo (``pfcbg-demo``, ``./dev demo``): PFC-BG over MAVSDK
  against an in-process SITL, then in-process beside the baselines.
- ``evaluation.vision_agreement``: the harness that renders hovering poses, runs the
  vision pipelines and compares their states with the ground truth's (docs/vision.md).
- ``evaluation.path_agreement``: the same seeded scenes and learners flown in-process and
  over MAVSDK against a SITL, compared (docs/mission.md, "The two paths agree").
"""
