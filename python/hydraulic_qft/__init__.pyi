from os import PathLike
from typing import Any, Iterable, Optional, Union

import numpy as np

_Path = Union[str, PathLike]

class DesignError(ValueError): ...

def analyze(
    plant: Optional[_Path] = None,
    design: _Path = "paper",
    vary: Optional[Union[str, Iterable[str]]] = None,
    points: int = 3,
    dense: int = 2000,
) -> dict[str, Any]: ...
def design(
    plant: Optional[_Path] = None,
    specs: _Path = "paper",
    m: Optional[float] = None,
    ms: Optional[float] = None,
    structure: str = "auto",
    seed: int = 0,
) -> dict[str, Any]: ...
def step(
    design: Union[_Path, dict[str, Any]] = "paper",
    plant: Optional[_Path] = None,
    amplitude: float = 1000.0,
    t_end: float = 3.0,
    dt: float = 1e-3,
) -> tuple[np.ndarray, np.ndarray]: ...
