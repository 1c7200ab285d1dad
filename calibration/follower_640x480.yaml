%YAML:1.0
---
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 457.1003480554424, 0., 319.45555459398417, 0.,
       456.96544022250418, 240.31692316094771, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0.0015757745717776539, 0.0012496525095835528, 0., 0., 0. ]
tag_size_m: 0.20000000000000001
reprojection_rms: 0.2352439894386871
