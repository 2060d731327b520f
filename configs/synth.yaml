# s2d synth: procedural indoor RGB-D sequences (core/include/s2d/core/synthetic.h).
# Every key is optional; these are the defaults.
seed: 1                 # scene + trajectory seed
num_frames: 300         # frames
fps: 30                 # Hz
width: 640              # px (NYU colour intrinsics rescaled to width x height)
height: 480             # px

# Room
room_size_min_m: 3.0    # smallest room width/length, metres
room_size_max_m: 8.0    # largest, metres
room_height_min_m: 2.5  # metres
room_height_max_m: 3.2  # metres
num_objects: 14         # furniture placement attempts
num_pictures: 5         # pictures on the walls
max_lights: 3           # 1..max_lights point lights
shadows: true           # shadow rays
plain_wall_chance: 0    # chance that each wall and the ceiling is one flat colour (textureless)

# Hand-held camera
camera_speed_mps: 0.35     # m/s
camera_height_min_m: 1.1   # metres
camera_height_max_m: 1.6   # metres
position_jitter_m: 0.04    # hand shake amplitude, metres
rotation_jitter_deg: 3.0   # rotation shake amplitude, degrees
look_sweep_deg: 30.0       # slow look-around amplitude, degrees
min_clearance_m: 0.5       # camera centre to any surface, metres

# Sensor effects (off; `s2d synth --noise` turns on a Kinect-like set)
depth_noise_std_m: 0       # depth noise std at 1 m (grows with z^2), metres
depth_edge_holes: false    # drop depth at depth discontinuities
image_noise_std: 0         # colour noise std, 0..255
blur_sigma_px: 0           # Gaussian blur, px
max_depth_m: 0             # no depth beyond this, metres (0 = off)

num_threads: 2
