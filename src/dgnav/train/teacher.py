"""The imitation teachers, defined beside the agent that runs them (:mod:`dgnav.agent.teacher`)."""

from dgnav.agent.teacher import GeodesicTeacher, ReferencePathTeacher, make_teacher

__all__ = ["GeodesicTeacher", "ReferencePathTeacher", "make_teacher"]
