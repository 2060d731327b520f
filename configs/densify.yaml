# `s2d densify --config configs/densify.yaml` (DepthPredictorOptions,
# densify/include/s2d/densify/depth_predictor.h). Command-line flags override.
# Backends: cnn (model_path empty: the shipped model), torchscript (needs model_path), nearest,
# delaunay, ipbasic, bilateral.
backend: delaunay
model_path: ""
num_threads: 2                   # intra-op threads for the LibTorch backends
max_distance_to_sample_px: 0     # trusted region cap (px at input resolution); 0 = convex hull only
confidence_disagreement: 0      # > 0: confidence also halves per this relative departure from the Delaunay fill (s2d densemap: 0.05)
