num_threads: 100000
width: 1
height: 480
