# stagecapd replaying a recorded or simulated session: the README demo.
#   build/bin/stagecapd --config config/replay-demo.yaml
# (scripts/demo.sh simulates build/demo/stage_lights first and passes
# --replay with its own build directory.)
studio: {name: replay_demo}
# Every camera of the session, its calibration, frame rate and actor.
# pacing: recorded = real time at the recorded timestamps (the session's 30
# fps), dropping whole framesets when the pipeline falls behind, as with live
# cameras; consumer = as fast as the pipeline takes them, nothing dropped
# (with when_behind: wait; `stagecapd --pacing consumer` for a replay that
# must match offline tracking frame for frame).
replay: {session: ../build/demo/stage_lights, pacing: recorded, loop: false, preload: true}
pipeline:
  method: full            # bt | bt_det | full
  detections: session     # the session's detections/ (blazepose: in-process BlazePose)
  max_in_flight: 2        # framesets inside the flow graph at once
  when_behind: drop       # the live policy: drop whole framesets, counted, never queue
  rounds: 2               # at most; rounds 2.. only when the fit moved a joint >= next_round_shift_m
  next_round_shift_m: 0.03
  iterations: 15
publish: {endpoint: 'tcp://127.0.0.1:5555', send_hwm: 100, header_interval_s: 1}
# The live latency: the filter without look-ahead (each pose published as
# soon as it is tracked). lag_frames: 1 (the service's default) publishes a
# frame with the next, one frame period later, for a lower error
# (docs/service.md "Output smoothing").
smoothing: {enabled: true, lag_frames: 0}
# Also as VMC for an animation tool (or run `stagecap vmc --to HOST:PORT` beside it):
#   publish: {endpoint: ..., vmc: {host: 127.0.0.1, port: 39539}}
# The published poses are smoothed (one frame of look-ahead); to stream the raw tracker:
#   smoothing: {enabled: false}
control: {endpoint: 'tcp://127.0.0.1:5556'}
# The web monitor: open http://127.0.0.1:8080/ while it runs (replay: {loop: true}
# keeps it going). Loopback only; another address needs `token:` (16+ characters).
monitor: {listen: '127.0.0.1:8080', recordings_dir: ../build/demo/recordings}
status_interval_s: 5
exit_at_end: true
