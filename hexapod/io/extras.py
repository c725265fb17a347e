"""The optional libraries of the file formats: imported when a format is used, named when missing.

Each format beyond CSV and ``.npz`` needs one library, installed with the
package's extra of the same purpose (``pip install hexapod-pose[tdms]``).
Importing it only when a file of that format is read or written keeps the
other formats (and ``import hexapod``) free of it.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from estimation.errors import ConfigError

#: Format -> (module imported, distribution name, extra that installs it).
EXTRAS: dict[str, tuple[str, str, str]] = {
    "parquet": ("pyarrow.parquet", "pyarrow", "parquet"),
    "tdms": ("nptdms", "npTDMS", "tdms"),
    "mdf": ("asammdf", "asammdf", "mdf"),
    "hdf5": ("h5py", "h5py", "hdf5"),
}


def require(fmt: str) -> ModuleType:
    """The library of format ``fmt`` (a key of :data:`EXTRAS`), imported.

    Raises
    ------
    ConfigError
        One line naming the library and the extra that installs it.
    """
    module, distribution, extra = EXTRAS[fmt]
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise ConfigError(f"{fmt} files need {distribution}, which is not installed ({exc}): "
                          f"pip install hexapod-pose[{extra}]") from None


__all__ = ["EXTRAS", "require"]
