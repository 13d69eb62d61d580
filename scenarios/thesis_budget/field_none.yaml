# Error budget (docs/simulator.md, "Error budget"): field_all.yaml with every source off (the
# thesis hardware's geometry, the clean simulator's sensors, calibrations perfect).
base: field_all.yaml
realism: {stereo_calibration: false, stereo_sync: false, rolling_shutter: false,
          auto_exposure: false, ball_occlusion: false, servo: false, rig_level: false,
          clock: false, terrain: false, sinkage: false, engine_vibration: false, dust: false,
          grass_motion: false, frame_timing: false, camera_calibration: false}
