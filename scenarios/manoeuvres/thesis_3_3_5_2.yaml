# Thesis 3.3.5.2 (docs/simulator.md): main clutch engaged at t = 0, throttle 0.8.
name: thesis_3_3_5_2
segments:
  - {duration: 20, gear: 3, throttle: 0.8, main_clutch: 1, left_clutch: 1, right_clutch: 1, brake: 0, note: straight}
  - {duration: 5, right_clutch: 0, note: right clutch out}
  - {duration: 25, right_clutch: 1, note: straight again}
