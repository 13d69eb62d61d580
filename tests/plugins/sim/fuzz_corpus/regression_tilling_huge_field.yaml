vehicle:
  manoeuvre: {pattern: tilling, field_m: [1e7, 1e7], margin_m: 1.0, pass_spacing_m: 0.001}
sensors:
  down: {preset: tractor, rate_hz: 30}
