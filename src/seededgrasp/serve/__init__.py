"""The grasp service: ``seededgrasp serve`` (FastAPI, extra ``serve``) and its client."""

from seededgrasp.serve.client import GraspClient

__all__ = ["GraspClient"]
