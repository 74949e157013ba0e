"""Exploration scored over time: a policy explores on the pipeline's own map (the closed loop).

- `truth`: the true free space, rooms and objects an exploration is measured against;
- `curves`: coverage, precision, objects seen and mapped, rooms discovered and segmented over time;
- `tour_oracle`: the ground-truth tour replayed as a policy, the reference;
- `loop`: the loop itself (`explore`) and its settings (`ExploreConfig`);
- `report`: the plot of the curves and the report's section.
"""
