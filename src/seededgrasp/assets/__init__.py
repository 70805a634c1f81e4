"""Asset files: where they are, and fetching/verifying them against the manifest."""

from seededgrasp.assets.location import cache_dir, find_root, root

__all__ = ["cache_dir", "find_root", "root"]
