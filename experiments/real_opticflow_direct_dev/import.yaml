# Import spec of the real downward-camera recording ../shared/data/real/opticflow_direct_dev
# (ris-lab/opticflow-direct; P. Chirarattananon, Bioinspir. Biomim. 13(3) 036004, 2018). The
# repository states no licence: it is used for evaluation only and never copied into this
# repository. One command makes the Furrow dataset (docs/dataset.md "Importing a recording"):
#   furrow import experiments/real_opticflow_direct_dev/import.yaml --out out/datasets/real_dev
# Paths are relative to this file (the repository is a sibling of ../shared, as in CI); give
# --images / --gt on the command line to import another copy. Each value is a fact from the
# recording's README, checked against the data (the time-offset estimate below confirms it).
images: ../../../shared/data/real/opticflow_direct_dev/images   # testN.png, N = 334..1699, not zero-padded
gt: ../../../shared/data/real/opticflow_direct_dev/mocap.csv     # 500 Hz motion capture of the camera
# time_s,frame,x_m,y_m,z_m,qx,qy,qz: the quaternion without its scalar part
gt-columns: {t: time_s, x: x_m, y: y_m, z: z_m, qx: qx, qy: qy, qz: qz}
gt-frame-column: frame   # each row logs the index of the image being taken: a frame's time
latency: 0.084           # is the first row logging it, minus the authors' 84 ms exposure lag
gt-pose: camera          # the mocap tracks the camera ...
gt-forward: -x           # ... and at mocap yaw 0 the image top points along mocap -x;
gt-orientation: world-in-tracked  # its quaternion rotates world into camera coordinates: read as
                         # given, the images would turn against it (the README's "the image
                         # turns by minus the change of the mocap yaw"); --estimate-offset checks
focal: 471               # px at 320x240 (the authors' 0.5 / 235.5 rad per pixel); no distortion
height: gt-median        # flown at 0.13-1.31 m: the median height; heading is scale-free
floor-z: 0.013           # the authors subtract 13 mm from the mocap z for the floor
ahead: 0                 # the camera is the vehicle: no axle offset
