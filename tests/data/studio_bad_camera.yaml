# One usable in-process Fake camera and one that does not exist: the
# recording goes on with the first, the second is named on stderr.
studio: {name: bad_camera}
sync: {fps: 30}
defaults: {width: 160, height: 120, buffers: 16}
cameras:
  - {name: cam_01, backend: aravis, id: Fake_1}
  - {name: cam_02, backend: aravis, id: Fake_99}
