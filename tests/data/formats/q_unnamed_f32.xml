<?xml version="1.0"?>
<opencv_storage>
<K1 type_id="opencv-matrix">
  <rows>3</rows>
  <cols>3</cols>
  <dt>d</dt>
  <data>
    500. 0. 319.5 0. 500. 239.5 0. 0. 1.</data></K1>
<disparity_to_depth type_id="opencv-matrix">
  <rows>4</rows>
  <cols>4</cols>
  <dt>f</dt>
  <data>
    1. 0. 0. -319.5 0. 1. 0. -239.5 0. 0. 0. 500. 0. 0. 0.227272734 0.</data></disparity_to_depth>
</opencv_storage>
