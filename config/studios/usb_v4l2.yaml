# Two UVC webcams through V4L2 (YUYV and MJPEG), timestamps from the driver.
studio: {name: usb_pair}
sync: {policy: timestamp, fps: 30}
defaults: {width: 640, height: 480, fps: 30, buffers: 8}
cameras:
  - {name: cam_01, backend: v4l2, id: /dev/video0, format: YUYV}
  - {name: cam_02, backend: v4l2, id: /dev/video2, format: MJPEG, exposure_us: 10000}
