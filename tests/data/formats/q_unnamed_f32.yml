%YAML 1.2
---
K1: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 500., 0., 319.5, 0., 500., 239.5, 0., 0., 1. ]
disparity_to_depth: !!opencv-matrix
   rows: 4
   cols: 4
   dt: f
   data: [ 1., 0., 0., -319.5, 0., 1., 0., -239.5, 0., 0., 0., 500., 0.,
       0., 0.227272734, 0. ]
