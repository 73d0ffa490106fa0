# Four of Aravis' in-process Fake cameras (no hardware, no network) at VGA
# 30 fps: `stagecap record --config config/studios/fake4_vga30.yaml --out
# /tmp/take --duration 60` measures the recording path end to end.
studio: {name: fake4_vga30}
sync: {policy: timestamp, fps: 30, tolerance_periods: 0.5, deadline_periods: 8, queue_capacity: 8}
reconnect_interval_s: 1
recording: {codec: huffyuv, writer_queue: 16, checkpoint_s: 1}
defaults: {format: Mono8, width: 640, height: 480, fps: 30, buffers: 32}
cameras:
  - {name: cam_01, backend: aravis, id: Fake_1}
  - {name: cam_02, backend: aravis, id: Fake_1}
  - {name: cam_03, backend: aravis, id: Fake_1}
  - {name: cam_04, backend: aravis, id: Fake_1}
