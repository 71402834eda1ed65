"""The played contacts in the recording: their time series, the samples that move the true robot,
and one recorded posture per contact.

Contacts follow one another on the ``sim_time`` timeline (play order, a gap apart), so that one
robot plays them all; ``contact_time`` is each contact's own clock, which overlays the series of
every contact; ``contact`` (sequence, play order) holds one row per contact: its outcome and its
recorded posture. Series entities are grouped by quantity, ``contacts/<quantity>/<side>_<row>``,
so that one plot shows a quantity for every contact.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import rerun as rr

from planecal.campaign.folder import CampaignFolder
from planecal.campaign.recording.rerun_log import Recording
from planecal.campaign.results import ContactAttempt

SERIES = {
    "force_n": ("Fx [N]", "Fy [N]", "Fz [N]"),
    "moment_nm": ("Mx [N m]", "My [N m]", "Mz [N m]"),
    "normal_distance_m": ("true normal distance [m]",),
    "true_force_n": ("true normal force [N]",),
    "n_touching": ("fingertips touching",),
    "phase": ("phase index (sim.PHASES)",),
}
"""The logged arrays of a contact's npz (`planecal.sim.TimeSeries`) and their series names."""
STEPS = ("n_touching", "phase")
"""Piecewise-constant series: logged at their changes only (and the last sample), drawn as
steps: the same plot for a fraction of the rows."""
FREE, DESCEND, RECORD = 0, 1, 3
"""Indices in `planecal.sim.PHASES` of the free motion and the descent (series decimated) and
of the recording window."""
TOUCH_LEAD_S = 0.25
"""The last this many seconds [s] of each descent are logged at the control rate, like the
phases after it (the first touch and the admittance's transient); the rest of the descent (the
hand nearing the table at millimetres per second, the wrist reading no force) is decimated as
the free motion is: a third of the series' samples, which nobody reads at 125 Hz."""
OUTCOME = ("z_mm", "tilt_deg", "peak_force_n")
"""Truth values of a played contact (its json's ``truth``), logged on the ``contact`` timeline."""
XYZ_COLORS = ((220, 50, 50), (50, 170, 50), (50, 90, 220))


@dataclass(frozen=True)
class LoggedContact:
    """One logged contact: where it sits on ``sim_time`` and its true fingertip contacts.

    Attributes:
        index: its row on the ``contact`` timeline (play order among the logged ones).
        key: ``<side>_<row>``, its files' name in contacts/.
        side: the chain that played it.
        record_s: the recorded instant on sim_time [s]: the middle sample of its recording window
            (a sample's time: the window's mean time is no multiple of a microsecond, which the
            Arrow reader of the recording refuses to convert) (its
            last sample if it never recorded).
        end_s: its last sample on sim_time [s].
        touching: (3,) whether each fingertip touched the true table (its json's truth).
        fingertip_force_n: (3,) each fingertip's true normal force [N] (0 where unknown).
    """

    index: int
    key: str
    side: str
    record_s: float
    end_s: float
    touching: tuple[bool, ...]
    fingertip_force_n: tuple[float, ...]


class ContactLog:
    """Logs every played contact of ``played`` (stages/experiment.json order) found in
    ``root/contacts``; keeps the decimated encoder samples and the recorded postures.

    Args:
        rec: the recording.
        folder: the campaign folder.
        played: the experiment's attempts, in play order.
        period_s: one encoder sample per this period [s] moves the robot; the free-motion part
            of the series is decimated to the same period.
        gap_s: pause between two contacts on ``sim_time`` [s].

    Attributes:
        motion_times: (M,) sim_time [s] of the kept encoder samples.
        motion_encoders: (M, 32) their joint angles [rad] (scene joint order).
        recorded: (C, 32) each logged contact's mean encoders over its recording window (its
            last sample if it never recorded) [rad].
        contacts: (C,) `LoggedContact`, the same rows.
    """

    def __init__(
        self,
        rec: Recording,
        folder: CampaignFolder,
        played: list[ContactAttempt],
        period_s: float,
        gap_s: float,
    ):
        self.rec = rec
        times, encoders, recorded, starts, labels, outcomes = [], [], [], [], [], []
        self.contacts: list[LoggedContact] = []
        offset = 0.0
        for c in played:
            key = c.stem
            z = folder.contact_series(c.side, c.row)
            if z is None:
                continue
            t, enc = np.asarray(z["t_s"], dtype=float), np.asarray(z["encoders_rad"])
            if t.size == 0:
                continue
            self._log_series(key, z, offset + t, t, period_s)
            keep = _decimate(t, period_s)
            times.append(offset + t[keep])
            encoders.append(enc[keep])
            window = np.asarray(z["phase"]) == RECORD
            recorded.append(enc[window].mean(axis=0) if window.any() else enc[-1])
            record = folder.contact(c.side, c.row)
            truth = (record.truth if record else None) or {}
            self.contacts.append(
                LoggedContact(
                    len(self.contacts),
                    key,
                    c.side,
                    offset + (t[window][window.sum() // 2] if window.any() else t[-1]),
                    offset + t[-1],
                    tuple(bool(b) for b in truth.get("touching") or (False,) * 3),
                    tuple(float(f) for f in truth.get("fingertip_force_n") or (0.0,) * 3),
                )
            )
            starts.append(offset + t[0])
            labels.append(f"{key}: {c.reason}" + ("" if c.success else " (failed)"))
            outcomes.append(_outcome(truth, c.success))
            offset += t[-1] + gap_s
        self.motion_times = np.concatenate(times) if times else np.zeros(0)
        self.motion_encoders = np.vstack(encoders) if encoders else np.zeros((0, 32))
        self.recorded = np.array(recorded)
        if labels:
            rec.rec.send_columns(
                "contacts/log",
                indexes=[rr.TimeColumn("sim_time", duration=starts)],
                columns=rr.TextLog.columns(text=labels),
            )
            index = [rr.TimeColumn("contact", sequence=np.arange(len(labels)))]
            for j, name in enumerate(("success", *OUTCOME)):
                rec.log_series(f"contacts/outcome/{name}", np.array(outcomes)[:, j], index)

    def _log_series(
        self, key: str, z, sim_time_s: np.ndarray, own_time_s: np.ndarray, period_s: float
    ) -> None:
        phase = np.asarray(z["phase"])
        sampled = np.union1d(_decimate(own_time_s, period_s), _control_rate(phase, own_time_s))
        for name, labels in SERIES.items():
            if name not in z:
                continue
            entity = f"contacts/{name}/{key}"
            values = np.asarray(z[name])
            keep = _changes(values) if name in STEPS else sampled
            self.rec.log_series(
                entity,
                values[keep],
                [
                    rr.TimeColumn("sim_time", duration=sim_time_s[keep]),
                    rr.TimeColumn("contact_time", duration=own_time_s[keep]),
                ],
            )
            self.rec.rec.log(
                entity,
                rr.SeriesLines(
                    names=[f"{key} {n}" for n in labels],
                    colors=XYZ_COLORS if len(labels) == 3 else None,
                    interpolation_mode="StepAfter" if name in STEPS else None,
                ),
                static=True,
            )


def _outcome(truth: dict, success: bool) -> list[float]:
    """[success, truth z_mm, tilt_deg, peak_force_n] of a contact (NaN where unknown)."""
    return [float(success)] + [
        float("nan") if truth.get(k) is None else float(truth[k]) for k in OUTCOME
    ]


def _changes(values: np.ndarray) -> np.ndarray:
    """Indices of the first sample, every change and the last sample of a step signal."""
    return np.unique(np.r_[0, np.flatnonzero(np.diff(values)) + 1, len(values) - 1])


def _control_rate(phase: np.ndarray, t_s: np.ndarray) -> np.ndarray:
    """Indices logged at every control tick: past the descent, and each descent's last
    `TOUCH_LEAD_S`."""
    full = phase > DESCEND
    descent = phase == DESCEND
    for end in np.flatnonzero(descent & ~np.r_[descent[1:], False]):
        full |= descent & (t_s <= t_s[end]) & (t_s >= t_s[end] - TOUCH_LEAD_S)
    return np.flatnonzero(full)


def _decimate(t_s: np.ndarray, period_s: float) -> np.ndarray:
    """Indices of one sample per ``period_s`` (the first of each period), and the last one."""
    bins = np.floor((t_s - t_s[0]) / period_s)
    keep = np.flatnonzero(np.r_[True, np.diff(bins) > 0])
    return np.unique(np.r_[keep, len(t_s) - 1])
