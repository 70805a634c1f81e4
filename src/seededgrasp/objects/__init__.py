"""Objects to grasp: YCB meshes from the asset root, a procedural set, or a user's folder."""

from seededgrasp.objects.mjcf import add_object
from seededgrasp.objects.sets import SET_NAMES, ObjectSet, eval_ids, load_set
from seededgrasp.objects.spec import ObjectSpec, Part

__all__ = ["SET_NAMES", "ObjectSet", "ObjectSpec", "Part", "add_object", "eval_ids", "load_set"]
