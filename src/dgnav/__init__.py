"""dgnav: DGNav (dynamic topological maps for VLN-CE) on a procedurally generated benchmark."""

__version__ = "0.1.0"
