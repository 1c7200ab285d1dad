%YAML:1.0
---
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 457.10034805517648, 0., 319.4555545942892, 0.,
       456.96544022228113, 240.31692316042177, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0.0015757745752348379, 0.0012496525011845491, 0., 0., 0. ]
tag_size_m: 0.16
reprojection_rms: 0.23524398943868685
