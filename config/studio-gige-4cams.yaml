# A studio with four GigE Vision cameras on a hardware trigger, BlazePose in
# process, the skeleton stream offered to the studio network with CURVE.
#   build/bin/stagecapd --config config/studio-gige-4cams.yaml
# Before the first run:
#   - set each camera's `id` (serial or Aravis id: `stagecap cameras`);
#   - calibrate (stagecap calibrate ... or an anipose/Pose2Sim TOML) into
#     calib/studio.toml with the camera names below;
#   - for a non-loopback publish endpoint, `stagecap keygen` and paste the
#     secret key below; subscribers get the public key
#     (`stagecap sub --endpoint tcp://HOST:5555 --server-key KEY`).
studio: {name: main_stage}
calibration: calib/studio.toml
sync: {policy: frame_id, fps: 60, deadline_periods: 4, queue_capacity: 8, max_pending: 16}
reconnect_interval_s: 1
recording: {codec: huffyuv, writer_queue: 16, checkpoint_s: 1}
defaults: {format: BayerRG8, width: 1280, height: 1024, fps: 60, buffers: 32,
           exposure_us: 4000, gain_db: 0, trigger: hardware, trigger_line: Line0,
           loss_timeout_s: 1}
cameras:
  - {name: cam_01, backend: aravis, id: "SERIAL01"}
  - {name: cam_02, backend: aravis, id: "SERIAL02"}
  - {name: cam_03, backend: aravis, id: "SERIAL03"}
  - {name: cam_04, backend: aravis, id: "SERIAL04"}
actor: actors/performer/actor.yaml   # stagecap actor build / fit-skeleton
pipeline:
  method: full
  detections: blazepose   # or external: a detector process PUSHes to external_endpoint
  model: full             # lite | full | heavy (build/models/mediapipe_pose)
  # Where BlazePose's points sit relative to our joints (stagecap detect-offsets);
  # measured on simulated sessions: ALL 4.45 -> 3.50 cm, neck 3.5 -> 1.9 cm.
  detection_offsets: detection/blazepose_full_offsets.yaml
  max_in_flight: 2
  when_behind: drop       # live: drop whole framesets, never stall the cameras
publish:
  endpoint: 'tcp://127.0.0.1:5555'   # 'tcp://0.0.0.0:5555' needs curve_secret_key
  # curve_secret_key: "<40 characters from stagecap keygen>"
  send_hwm: 100
  header_interval_s: 1
  # VMC (OSC over UDP) for VSeeFace, Warudo, Unity (EVMC4U), Unreal (VMC4UE):
  # vmc: {host: 127.0.0.1, port: 39539, rate_hz: 0}   # rate 0 = every frame
# The published poses' filter (on by default; docs/service.md "Output smoothing"):
# smoothing: {enabled: true, lag_frames: 1}   # lag 1 = one frame of look-ahead
control: {endpoint: 'tcp://127.0.0.1:5556'}
# The web monitor (docs/service.md "Web monitor"); another address than
# loopback needs a token of 16+ characters, given as ?token= or a bearer token:
# monitor: {listen: '127.0.0.1:8080', recordings_dir: recordings}
status_interval_s: 5
