"""sg_pipeline: the 3D scene graph pipeline under test (layers 1 to 5).

Built by issues 5 and 6; may import `sensors` (frame and dataset types) and `prompts`, never
`scenes` or `simharness`, and never reads ground truth.
"""
