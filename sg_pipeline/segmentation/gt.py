"""Ground-truth segmentation: one mask per rendered instance, labelled through the dataset's label map.

Only the per-pixel instance/ and semantic/ images and categories.json (the label map of the
semantic ids, no scene ground truth) are read, so this is the upper bound a real segmenter is
compared against.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
from scipy import ndimage

from sensors.dataset import DatasetReader
from sensors.frame import Frame
from sg_pipeline.errors import ConfigError
from sg_pipeline.segmentation.base import Mask

NO_INSTANCES_HINT = "use --segmenter detector or onnx:PATH"


def read_categories(root: str | os.PathLike) -> tuple[dict[int, str], set[int]]:
    """The label map of a dataset folder's semantic ids.

    Parameters
    ----------
    root : path
        The dataset folder; its categories.json is ``{"categories": [{"id", "name", "kind"}, ...]}``
        with kind "object" or "structure".

    Returns
    -------
    (dict of int to str, set of int)
        Category id -> name, and the ids of kind "object" (the rest is structure: walls, floors).
    """
    path = Path(root) / "categories.json"
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"missing {path}: the label map of the semantic ids (simharness render writes it)") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ConfigError(f"{path} is not JSON: {e}") from None
    items = doc.get("categories") if isinstance(doc, dict) else None
    if not isinstance(items, list):
        raise ConfigError(f'{path} has no "categories" list; expected {{"categories": [{{"id", "name", "kind"}}]}}')
    names: dict[int, str] = {}
    objects: set[int] = set()
    for i, item in enumerate(items):
        ok = (isinstance(item, dict) and isinstance(item.get("id"), int) and not isinstance(item["id"], bool)
              and isinstance(item.get("name"), str) and item.get("kind") in ("object", "structure"))
        if not ok:
            raise ConfigError(f"{path} entry {i} = {item!r}: need an integer id, a name and kind "
                              f"'object' or 'structure'")
        names[item["id"]] = item["name"]
        if item["kind"] == "object":
            objects.add(item["id"])
    return names, objects


class GroundTruthSegmenter:
    """Masks straight from a frame's instance image.

    Parameters
    ----------
    label_map : dict of int to str
        Semantic category id -> class name.
    object_ids : set of int
        Category ids that are objects; instances whose majority category is anything else
        (structure, 0) are not returned.
    """

    name = "gt"

    def __init__(self, label_map: dict[int, str], object_ids: set[int]) -> None:
        self.label_map = dict(label_map)
        self.object_ids = set(object_ids)
        unnamed = sorted(self.object_ids - set(self.label_map))
        if unnamed:
            raise ConfigError(f"object category id {unnamed[0]} has no name in the label map "
                              f"(named ids: {sorted(self.label_map)})")

    @classmethod
    def from_dataset(cls, reader_or_root: DatasetReader | str | os.PathLike) -> GroundTruthSegmenter:
        """The segmenter of a dataset folder (its categories.json); `ConfigError` if it has no instance/ images."""
        root = reader_or_root.root if isinstance(reader_or_root, DatasetReader) else Path(reader_or_root)
        if not root.is_dir():
            raise ConfigError(f"no dataset folder at {root}")
        # Checked here as well as per frame so that a run fails before its first frame, not after loading.
        if not (root / "instance").is_dir():
            raise ConfigError(f"{root}: dataset has no instance/ images: {NO_INSTANCES_HINT}")
        return cls(*read_categories(root))

    def segment(self, frame: Frame) -> list[Mask]:
        """One mask per object instance id > 0 of `frame.instance`, by id.

        Parameters
        ----------
        frame : Frame
            Needs `instance` and `semantic` ((H, W) uint16).

        Returns
        -------
        list of Mask
            (H, W) bool masks, each exactly the pixels of its instance id; label from the most
            frequent semantic id under it (ties: the smallest id); score 1.0.
        """
        for kind in ("instance", "semantic"):
            if getattr(frame, kind) is None:
                raise ConfigError(f"frame {frame.index}: dataset has no {kind}/ images: {NO_INSTANCES_HINT}")
        instance, semantic = np.asarray(frame.instance), np.asarray(frame.semantic)
        out = []
        # find_objects gives every id's bounding box in one pass, so the majority vote runs on small crops.
        for label, sl in enumerate(ndimage.find_objects(instance.astype(np.int32)), start=1):
            if sl is None:
                continue
            crop = instance[sl] == label
            values, counts = np.unique(semantic[sl][crop], return_counts=True)
            category = int(values[np.argmax(counts)])
            if category not in self.object_ids:
                continue
            mask = np.zeros(instance.shape, bool)
            mask[sl] = crop
            out.append(Mask(mask, self.label_map[category], 1.0))
        return out
