# A 360 deg camera (Insta360 / Ricoh Theta class) writing 1920x960 equirectangular images:
# longitude across u, latitude down v, the seam behind the camera (docs/method.md section 2).
# camera_model equirectangular is visnav's extension of Kalibr's format; it has no intrinsics.
cam0:
  camera_model: equirectangular
  intrinsics: []
  distortion_model: none
  distortion_coeffs: []
  resolution: [1920, 960]
