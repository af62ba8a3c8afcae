"""The session's automatic steps: fit the demonstration, modify the DMP after a correction.

Each runs inside :meth:`TeachingSession._automatic`: an error leads to the ``error`` state.

Both are idempotent: what a step produces is committed in one transaction (the DMP linked to
its demonstration; the corrected DMP, merged trajectory and correction record together), and a
step repeated on resume first looks for what an earlier run already committed and continues
with it instead of storing it a second time. A step's log line is written after its commit.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from dmp_teach.errors import CorrectionError
from dmp_teach.workflow import events as ev
from dmp_teach.workflow.advice import marked_after, seconds_into
from dmp_teach.workflow.junction import kept_motion_moved_mm
from dmp_teach.workflow.poses import coordinates_for
from dmp_teach.workflow.steps import correct_recordings, fit_recording

if TYPE_CHECKING:
    from dmp_teach.storage.models import CorrectionRecord
    from dmp_teach.workflow.context import StepContext


def create_dmp(ctx: StepContext) -> None:
    """Fit a DMP to the saved demonstration, store it, fire ``fitted`` (automatic step).

    A DMP already committed for this demonstration (dmp-teach stopped after storing it) is
    taken as it is, not fitted and stored again.
    """
    session = ctx.session
    assert session.demonstration is not None and session.demonstration_id is not None
    with ctx.automatic("creating the DMP"):
        existing = ctx.store.dmp_of_demonstration(session.demonstration_id)
        if existing is not None:
            ctx.set_dmp(existing)
            ctx.fire("fitted", dmp_id=session.dmp_id, resumed=True)
            ctx.emit(ev.DmpChanged(session.dmp_id, "demonstration"))
            ctx.log(
                f"DMP {session.dmp_id} ({existing.name}) was already created from the "
                f"demonstration (trajectory {session.demonstration_id}) before dmp-teach "
                "stopped; continuing with it"
            )
            return
        spec = session.options.fit_spec()
        coordinates = coordinates_for(spec.formulation, session.robot)
        fitted = fit_recording(session.demonstration, spec, coordinates=coordinates)
        for note in fitted.notes:
            ctx.log(note)
        dmp = fitted.dmp
        session.timings["fit"] = fitted.seconds
        record = ctx.store.add_dmp(
            dmp,
            fit_spec=fitted.spec,
            origin="demonstration",
            parent_id=None,
            robot=session.robot,
            scenario=session.options.scenario,
            note=session.options.operator_note,
            demonstration_id=session.demonstration_id,
        )
        ctx.set_dmp(record, dmp)
        ctx.fire("fitted", dmp_id=session.dmp_id, fit_ms=1e3 * session.timings["fit"])
        ctx.emit(ev.DmpChanged(session.dmp_id, "demonstration"))
        ctx.log(
            f"DMP {session.dmp_id} ({record.name}) created from the demonstration "
            f"in {1e3 * session.timings['fit']:.1f} ms"
        )


def modify(ctx: StepContext) -> None:
    """Correct the current DMP with the saved deficient and corrective recordings and the mark,
    store the result in one transaction, fire ``modified`` (automatic step).

    A correction of the same recordings already committed (dmp-teach stopped after storing it)
    is taken as it is, not computed and stored again.
    """
    session = ctx.session
    deficient, corrective = session.deficient, session.corrective
    assert deficient is not None and corrective is not None
    assert session.mark_sample is not None and session.mark_time is not None
    assert session.deficient_id is not None and session.corrective_id is not None
    parent_id = session.dmp_id
    assert parent_id is not None
    with ctx.automatic("modifying the DMP"):
        existing = ctx.store.find_correction(parent_id, session.deficient_id, session.corrective_id)
        if existing is not None:
            _continue_with(ctx, existing)
            return
        if session.mark_sample >= corrective.n_samples - 1:
            raise CorrectionError(
                f"the separation mark ({seconds_into(corrective, session.mark_sample)}) is at "
                f"the end of the corrective recording ({corrective.duration:.2f} s); mark "
                "where the motion was still good, before demonstrating the right ending"
            )
        assert session.dmp is not None
        spec = session.options.correction_spec(session.robot.limits, session.dmp.formulation)
        coordinates = coordinates_for(spec.fit.formulation, session.robot)
        corrected = correct_recordings(
            deficient, corrective, session.mark_time, spec, coordinates=coordinates
        )
        for note in corrected.notes:
            ctx.log(note)
        result = corrected.result
        modify_s = corrected.seconds
        session.timings["modify"] = modify_s
        correction, record = ctx.store.add_correction_result(
            result,
            parent_id=parent_id,
            deficient_id=session.deficient_id,
            corrective_id=session.corrective_id,
            robot=session.robot,
            scenario=session.options.scenario,
            note=session.options.operator_note,
            spec=spec,
        )
        session.correction = result
        session.correction_id = correction.id
        ctx.set_dmp(record, result.dmp)
        ctx.fire(
            "modified",
            dmp_id=session.dmp_id,
            correction_id=session.correction_id,
            modify_ms=1e3 * modify_s,
        )
        ctx.emit(
            ev.CorrectionResult(
                correction.id,
                record.id,
                parent_id,
                int(result.cut_index),
                int(result.mark_index),
                1e3 * modify_s,
            )
        )
        ctx.emit(ev.DmpChanged(session.dmp_id, "correction"))
        ctx.log(
            f"DMP {session.dmp_id} made from DMP {parent_id}: kept the first "
            f"{seconds_into(deficient, int(result.cut_index))} of the executed motion, then "
            f"your correction, marked {marked_after(corrective, int(result.mark_index))} "
            f"(in {1e3 * modify_s:.1f} ms)"
        )
        moved = kept_motion_moved_mm(result, session.robot, spec.fit.formulation)
        if moved is not None:
            ctx.log(
                f"the junction moved the kept motion up to {moved:.1f} mm off the executed "
                "path at the tool (it ends the kept part where your correction began)"
            )


def _continue_with(ctx: StepContext, correction: CorrectionRecord) -> None:
    """Make the DMP of an already committed ``correction`` current and fire ``modified``."""
    session = ctx.session
    assert correction.result_dmp_id is not None
    parent_id = session.dmp_id
    session.correction = None  # the engine's result was not kept; the record holds its facts
    session.correction_id = correction.id
    ctx.set_dmp(ctx.store.get_dmp(correction.result_dmp_id))
    ctx.fire("modified", dmp_id=session.dmp_id, correction_id=correction.id, resumed=True)
    ctx.emit(ev.DmpChanged(session.dmp_id, "correction"))
    ctx.log(
        f"DMP {session.dmp_id} was already made from DMP {parent_id} (correction "
        f"{correction.id}) before dmp-teach stopped; continuing with it"
    )
