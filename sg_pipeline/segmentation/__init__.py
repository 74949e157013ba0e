"""Instance segmentation backends: ground-truth masks, simulated detections, ONNX models."""
