board:
  type: charuco
  cols: 7
  rows: 5
  square_m: 0.16
  marker_m: 0.12
  dictionary: 4x4_50
