"""prunebot: from a picture of a dormant grapevine to cuts an arm can execute."""

from prunebot.errors import PrunebotError

__all__ = ["PrunebotError", "__version__"]
__version__ = "0.1.0"
