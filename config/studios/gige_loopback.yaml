# Aravis' fake GigE Vision camera over loopback (start it first:
# `arv-fake-gv-camera-0.8 -i 127.0.0.1`) next to two in-process Fake cameras.
studio: {name: gige_loopback}
sync: {policy: timestamp, fps: 30}
defaults: {format: Mono8, width: 640, height: 480, fps: 30, buffers: 32, loss_timeout_s: 1}
cameras:
  - {name: cam_01, backend: aravis, id: Aravis-Fake-GV01}
  - {name: cam_02, backend: aravis, id: Fake_1}
  - {name: cam_03, backend: aravis, id: Fake_1, format: BayerRG8}
