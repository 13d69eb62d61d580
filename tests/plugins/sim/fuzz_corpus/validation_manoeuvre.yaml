# Thesis 3.3.5.2 validation manoeuvre (open loop): 20 s straight in third gear, right clutch out
# for 5 s, straight again for 25 s. Downward camera at 30 Hz (320x240 to keep the 50 s short to
# generate), ground truth and actuators at 30 Hz.
name: validation_manoeuvre
seed: 33
vehicle:
  start: {x: 0.0, y: 0.0, theta: 0.0}
  manoeuvre:
    file: manoeuvres/thesis_3_3_5_2.yaml
sensors:
  down: {preset: tractor, rate_hz: 30, width: 320, height: 240}
  groundtruth: {rate_hz: 30}
  actuators: {rate_hz: 30}
texture: procedural
