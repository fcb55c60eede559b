"""coopsteer: haptic shared control of steering based on cooperative status (JHRI 2015)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("coopsteer")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
    __version__ = "0.0.0+unknown"

from coopsteer.assist.gain import gain  # noqa: E402
from coopsteer.config import Settings, load_config  # noqa: E402
from coopsteer.estimation.cooperative import estimate_status  # noqa: E402
from coopsteer.logs.score import metrics  # noqa: E402

__all__ = ["Settings", "__version__", "estimate_status", "gain", "load_config", "metrics"]
