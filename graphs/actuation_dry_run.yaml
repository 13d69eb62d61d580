# Actuation dry run (thesis 3.1-3.2, docs/actuation.md): the simulated power tiller drives the
# thesis' validation manoeuvre (3.3.5.2: straight, right clutch out for 5 s, straight again) and
# its actuator commands go through actuation.sink, which writes the frames it would send to the
# XBee link into a file instead of a serial port.
#
#   furrow run graphs/actuation_dry_run.yaml --var out=OUT --stats
#   furrow-actuation-decode OUT/actuator_frames.bin > OUT/actuator_frames.csv
#
# Replay (the default) is deterministic: a frame every 50 ms of stamp time, the same bytes on
# every run. --mode live sends them from the node's own thread every 50 ms of wall time (the
# tiller paced by --realtime). Either way the file starts with the safe state (no_command, until
# 3 fresh commands), and ends with 500 ms of safe frames flagged CLOSING. For the vehicle set
# actuators.device (e.g. /dev/ttyUSB0), wire `command` from the controller and `pose` from the
# EKF (fusion.ekf flags degraded poses), and run with --mode live.
name: actuation_dry_run
description: Simulated power tiller -> actuation.sink dry run (actuator frames with fail-safe)
vars:
  out: out/actuation_dry_run
  manoeuvre: ../scenarios/manoeuvres/thesis_3_3_5_2.yaml
nodes:
  - id: tiller
    type: sim.power_tiller
    params:
      manoeuvre: ${manoeuvre}
      rate_hz: 30
  - id: actuators
    type: actuation.sink
    params:
      dry_run: ${out}/actuator_frames.bin
      period_ms: 50
      watchdog_ms: 250
      clear_commands: 3
      close_ms: 500
    inputs:
      command: tiller.actuators
      pose: tiller.groundtruth
