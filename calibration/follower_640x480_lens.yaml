%YAML:1.0
---
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 457.15612333754353, 0., 319.90005201798448, 0.,
       457.22158081681198, 240.66493195966868, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.24757737786336259, 0.077395016865083432, 0., 0., 0. ]
tag_size_m: 0.20000000000000001
reprojection_rms: 0.23566619898039842
