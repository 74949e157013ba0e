"""Visual descriptors of image crops: a built-in one that needs no weights, and ONNX image encoders."""
