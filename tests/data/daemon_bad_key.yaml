# A daemon config with a typo in the pipeline section: rejected at start-up.
studio: {name: bad}
cameras:
  - {name: cam_01, backend: aravis, id: Fake_1}
pipeline: {method: full, max_inflight: 2}
