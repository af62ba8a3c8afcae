"""``DMP.fit_info`` with a lazily computed reproduction RMSE.

The default fit does no rollout: the RMSE of the reproduction against the demonstration costs one
full rollout, about as much as the fit itself, so it is computed the first time ``fit_info`` is
read (issue 10 item 4).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from dmp_teach.dmp.trajectory import Trajectory

if TYPE_CHECKING:
    from dmp_teach.dmp.model import DMP


class LazyFitInfo(dict[str, Any]):
    """``fit_info`` whose ``"rmse"`` is computed by one rollout on first read.

    Every read (``[]``, ``get``, ``in``, iteration, ``items``, ``len``, ``==``, ``dict(...)``)
    first adds ``"rmse"`` (rad, over all joints and samples): :meth:`DMP.reproduction_rmse`
    against the demonstration, or ``None`` if it is not finite.
    """

    def __init__(self, info: Mapping[str, Any], dmp: DMP, traj: Trajectory) -> None:
        super().__init__(info)
        self._pending: tuple[DMP, Trajectory] | None = (dmp, traj)

    def _resolve(self) -> None:
        if self._pending is not None:
            dmp, traj = self._pending
            self._pending = None
            with np.errstate(over="ignore", invalid="ignore"):
                rmse = dmp.reproduction_rmse(traj)
            super().__setitem__("rmse", rmse if math.isfinite(rmse) else None)

    def __getitem__(self, key: str) -> Any:
        self._resolve()
        return super().__getitem__(key)

    def get(self, key: str, default: Any = None) -> Any:
        self._resolve()
        return super().get(key, default)

    def __contains__(self, key: object) -> bool:
        self._resolve()
        return super().__contains__(key)

    def __iter__(self) -> Iterator[str]:
        self._resolve()
        return super().__iter__()

    def __len__(self) -> int:
        self._resolve()
        return super().__len__()

    def keys(self) -> Any:
        self._resolve()
        return super().keys()

    def items(self) -> Any:
        self._resolve()
        return super().items()

    def values(self) -> Any:
        self._resolve()
        return super().values()

    def __eq__(self, other: object) -> bool:
        self._resolve()
        return super().__eq__(other)

    __hash__ = None

    def __repr__(self) -> str:
        self._resolve()
        return super().__repr__()
