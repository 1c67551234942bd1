"""Topological mapping: waypoint prediction, the TopoGraph with ghost nodes, adaptive gamma."""
