"""Semantic vocabulary of the generated houses: room types, object categories, colours.

Category ids are what the world's segmentation returns per pixel; they are stable across
scenes (0 is void: no surface hit).
"""

from __future__ import annotations

ROOM_TYPES = (
    "hallway",
    "living room",
    "kitchen",
    "bedroom",
    "bathroom",
    "office",
    "dining room",
    "hall",
)

STRUCTURE_CATEGORIES = ("void", "wall", "floor", "ceiling", "door frame")
OBJECT_CATEGORIES = (
    "sofa",
    "armchair",
    "table",
    "chair",
    "bed",
    "plant",
    "cabinet",
    "tv",
    "lamp",
    "shelf",
    "barrier",
    "fridge",
    "bathtub",
    "toilet",
    "sink",
    "desk",
    "counter",
    "pillar",
)
CATEGORIES = STRUCTURE_CATEGORIES + OBJECT_CATEGORIES
CATEGORY_ID = {name: i for i, name in enumerate(CATEGORIES)}

# Named colours: the words an instruction may use, with their RGB in [0, 1].
COLORS = {
    "red": (0.78, 0.16, 0.14),
    "orange": (0.90, 0.50, 0.12),
    "yellow": (0.92, 0.80, 0.20),
    "green": (0.20, 0.58, 0.25),
    "blue": (0.18, 0.32, 0.75),
    "purple": (0.50, 0.25, 0.62),
    "pink": (0.92, 0.55, 0.70),
    "brown": (0.48, 0.30, 0.16),
    "black": (0.10, 0.10, 0.11),
    "white": (0.93, 0.93, 0.91),
    "grey": (0.55, 0.56, 0.57),
}

# Floor and wall colour per room type (RGB in [0, 1]); each room jitters them slightly.
ROOM_COLORS = {
    "hallway": {"floor": (0.62, 0.60, 0.56), "wall": (0.86, 0.84, 0.78)},
    "living room": {"floor": (0.55, 0.38, 0.22), "wall": (0.93, 0.86, 0.70)},
    "kitchen": {"floor": (0.80, 0.80, 0.82), "wall": (0.70, 0.85, 0.72)},
    "bedroom": {"floor": (0.66, 0.50, 0.34), "wall": (0.72, 0.78, 0.92)},
    "bathroom": {"floor": (0.85, 0.88, 0.90), "wall": (0.55, 0.78, 0.82)},
    "office": {"floor": (0.40, 0.42, 0.46), "wall": (0.90, 0.90, 0.88)},
    "dining room": {"floor": (0.45, 0.28, 0.18), "wall": (0.92, 0.74, 0.62)},
    "hall": {"floor": (0.75, 0.70, 0.60), "wall": (0.96, 0.95, 0.90)},
}
CEILING_RGB = (0.97, 0.97, 0.96)
DOOR_FRAME_RGB = (0.40, 0.26, 0.14)
