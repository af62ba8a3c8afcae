"""The session's automatic steps: fit the demonstration, modify the DMP after a correction.

Each runs inside :meth:`TeachingSession._automatic`: an error leads to the ``error`` state.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import numpy as np

from dmp_teach.errors import CorrectionError
from dmp_teach.workflow import events as ev

if TYPE_CHECKING:
    from dmp_teach.workflow.session import TeachingSession


def create_dmp(session: TeachingSession) -> None:
    """Fit a DMP to the saved demonstration, store it, fire ``fitted`` (automatic step)."""
    from dmp_teach.dmp import DMP

    assert session.demonstration is not None
    with session._automatic("creating the DMP"):
        demonstration = session._trimmed(session.demonstration, "the demonstration")
        t0 = time.perf_counter()
        dmp = DMP.fit_trajectory(demonstration, **session.options.fit_options)
        session.timings["fit"] = time.perf_counter() - t0
        record = session._store.add_dmp(
            dmp,
            origin="demonstration",
            parent_id=None,
            robot=session.robot,
            scenario=session.options.scenario,
            note=session.options.operator_note,
            demonstration_id=session.demonstration_id,
        )
        session._set_dmp(record, dmp)
        session._fire("fitted", dmp_id=session.dmp_id, fit_ms=1e3 * session.timings["fit"])
        session._emit(ev.DmpChanged(session.dmp_id, "demonstration"))
        session._log(
            f"DMP {session.dmp_id} created from demonstration {session.demonstration_id} "
            f"in {1e3 * session.timings['fit']:.1f} ms"
        )


def modify(session: TeachingSession) -> None:
    """Correct the current DMP with the saved deficient and corrective recordings and the mark,
    store the result, fire ``modified`` (automatic step)."""
    from dmp_teach.dmp import correct

    deficient = session.deficient
    corrective = session.corrective
    assert deficient is not None and corrective is not None
    assert session.mark_sample is not None and session.mark_time is not None
    with session._automatic("modifying the DMP"):
        if session.mark_sample >= corrective.n_samples - 1:
            raise CorrectionError(
                f"the separation mark (sample {session.mark_sample}) is at the end of the "
                f"corrective recording ({corrective.n_samples} samples); mark where the "
                "motion was still good, before demonstrating the right ending"
            )
        kwargs = _correction_options(session)
        if session.options.trim_rest:  # only the tail: the mark's sample index stays valid
            tail = session._trimmed(
                corrective.slice(session.mark_sample),
                "the corrective demonstration (after the mark)",
                start=False,
            )
            corrective = corrective.slice(0, session.mark_sample + tail.n_samples)
        t0 = time.perf_counter()
        result = correct(deficient, corrective, session.mark_time, **kwargs)
        modify_s = time.perf_counter() - t0
        session.timings["modify"] = modify_s
        parent_id = session.dmp_id
        assert parent_id is not None
        record = session._store.add_dmp(
            result.dmp,
            origin="correction",
            parent_id=parent_id,
            robot=session.robot,
            scenario=session.options.scenario,
            note=session.options.operator_note,
        )
        merged_id = session._store.add_trajectory(result.merged.with_kind("merged"), record.id)
        assert session.deficient_id is not None and session.corrective_id is not None
        session.correction_id = session._store.add_correction(
            parent_dmp_id=parent_id,
            deficient_id=session.deficient_id,
            corrective_id=session.corrective_id,
            mark_time=session.mark_time,
            mark_sample=session.mark_sample,
            auto_cut=int(result.auto_cut_index),
            final_cut=int(result.cut_index),
            lam=float(result.lam),
            limits=_limits_used(session),
            result_dmp_id=record.id,
            merged_id=merged_id,
        )
        session.correction = result
        session._set_dmp(record, result.dmp)
        session._fire(
            "modified",
            dmp_id=session.dmp_id,
            correction_id=session.correction_id,
            modify_ms=1e3 * modify_s,
        )
        session._emit(
            ev.CorrectionResult(
                session.correction_id,
                record.id,
                parent_id,
                int(result.cut_index),
                int(result.mark_index),
                1e3 * modify_s,
            )
        )
        session._emit(ev.DmpChanged(session.dmp_id, "correction"))
        session._log(
            f"DMP {session.dmp_id} made from DMP {parent_id}: kept the executed motion up to "
            f"sample {int(result.cut_index)}, the correction from sample "
            f"{int(result.mark_index)}, in {1e3 * modify_s:.1f} ms"
        )


def _correction_options(session: TeachingSession) -> dict[str, Any]:
    """Keyword arguments of :func:`dmp_teach.dmp.correct` from the session's options."""
    kwargs: dict[str, Any] = {}
    if session.options.lam is not None:
        kwargs["lam"] = session.options.lam
    if session.options.correction_limits:
        limits = session.robot.limits
        kwargs["position_limits"] = (
            np.asarray(limits.lower, float),
            np.asarray(limits.upper, float),
        )
        kwargs["velocity_limits"] = np.asarray(limits.velocity, float)
    kwargs.update(session.options.fit_options)
    return kwargs


def _limits_used(session: TeachingSession) -> dict[str, Any] | None:
    """The joint limits given to the correction QP, as stored in the correction record."""
    if not session.options.correction_limits:
        return None
    lim = session.robot.limits
    return {
        "position_lower": np.asarray(lim.lower, float).tolist(),
        "position_upper": np.asarray(lim.upper, float).tolist(),
        "velocity": np.asarray(lim.velocity, float).tolist(),
    }
