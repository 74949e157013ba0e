"""Layer 3, rooms: Hydra's persistent-homology filtration of free space, split where structure narrows it.

The layer in modules: `config` (the settings), `segmentation` (the structure map, its clearance
field and the filtration that cuts it into rooms) and `open_plan` (rooms of one open space split
by what stands in them, `split_by_function`).
"""

from sg_pipeline.rooms.config import RULES, RoomsConfig
from sg_pipeline.rooms.open_plan import FUNCTIONS, split_by_function
from sg_pipeline.rooms.segmentation import FloorRooms, Room, RoomSegmentation, segment_rooms, structure_map

__all__ = ["FUNCTIONS", "RULES", "FloorRooms", "Room", "RoomSegmentation", "RoomsConfig", "segment_rooms",
           "split_by_function", "structure_map"]
