"""Prescribed-pressure mode: the aortic pressure P_ao(t) of one cycle from a CSV waveform.

CSV: ``time_s,pressure_mmHg`` rows (``#`` comments allowed), one cycle starting at t = 0,
strictly increasing times; it is treated as periodic and resampled to the run's sample count
by periodic linear interpolation. ``mean_mmHg`` rescales it (P ← P·target/mean) so the shape is
kept and the pressure stays positive (used by the autoregulation sweep)."""
from __future__ import annotations

import functools
import os
from importlib import resources

import numpy as np

from cow_interfaces.errors import ConfigError

DEFAULT_WAVEFORM = "aortic_pressure_default.csv"


def default_waveform_path() -> str:
    return str(resources.files("cow_heart").joinpath("data", DEFAULT_WAVEFORM))


def load_waveform(path: str):
    """(t, p) arrays of a waveform CSV; one-line errors naming the file and row. A file is
    read once per process while it is unchanged (runs of a study share it)."""
    if not os.path.isfile(path):
        raise ConfigError(f"{path}: waveform file not found")
    st = os.stat(path)
    t, p = _read_waveform(path, st.st_mtime_ns, st.st_size)
    return t.copy(), p.copy()


@functools.lru_cache(maxsize=32)
def _read_waveform(path, mtime_ns, size):
    t, p = [], []
    header_seen = False
    with open(path, encoding="utf-8", errors="replace") as f:
        for lineno, line in enumerate(f, 1):
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            cols = [c.strip() for c in line.split(",")]
            if not header_seen and not _is_number(cols[0]):
                header_seen = True
                if cols[:2] != ["time_s", "pressure_mmHg"]:
                    raise ConfigError(f"{path}: line {lineno}: header must be "
                                      f"'time_s,pressure_mmHg' (got {line!r})")
                continue
            if len(cols) != 2 or not all(_is_number(c) for c in cols):
                raise ConfigError(f"{path}: line {lineno}: expected two numbers "
                                  f"'time,pressure' (got {line!r})")
            t.append(float(cols[0]))
            p.append(float(cols[1]))
    t, p = np.array(t), np.array(p)
    if len(t) < 4:
        raise ConfigError(f"{path}: needs at least 4 samples (got {len(t)})")
    if not np.all(np.isfinite(t)) or not np.all(np.isfinite(p)):
        raise ConfigError(f"{path}: non-finite time or pressure value")
    if t[0] != 0.0 or np.any(np.diff(t) <= 0):
        raise ConfigError(f"{path}: times must start at 0 and increase strictly")
    if np.any(p <= 0) or np.max(p) > 400:
        raise ConfigError(f"{path}: pressures must be in (0, 400] mmHg "
                          f"(got {p.min():.4g}..{p.max():.4g})")
    return t, p


def _is_number(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


def resample(t, p, period: float, n: int, mean_mmhg: float | None = None) -> np.ndarray:
    """P_ao at t_k = k·period/n, k = 0..n−1, from one periodic cycle (t, p).

    The file's own cycle length is the next sample time after its last one (last time +
    mean step); its shape is stretched onto ``period``."""
    step = np.mean(np.diff(t))
    t_cycle = t[-1] + step
    tk = np.arange(n) * (t_cycle / n)
    out = np.interp(tk, np.append(t, t_cycle), np.append(p, p[0]))
    if mean_mmhg is not None:
        if not mean_mmhg > 0:
            raise ConfigError(f"heart.mean_mmHg must be > 0 (got {mean_mmhg})")
        out = out * (mean_mmhg / out.mean())
    return out


class PrescribedHeart:
    """P_ao(t) from a waveform, the same every cycle (the cerebral inflow is not fed back)."""

    mode = "prescribed"

    def __init__(self, waveform: str | None, period: float, samples: int,
                 mean_mmhg: float | None = None):
        self.path = waveform or default_waveform_path()
        t, p = load_waveform(self.path)
        self.period = float(period)
        self.p_ao = resample(t, p, self.period, samples, mean_mmhg)

    def cycle(self, cerebral_inflow=None) -> np.ndarray:
        return self.p_ao.copy()

    def metrics(self) -> dict:
        return {"mode": self.mode, "aortic_systolic_mmHg": float(self.p_ao.max()),
                "aortic_diastolic_mmHg": float(self.p_ao.min()),
                "aortic_mean_mmHg": float(self.p_ao.mean()), "waveform": self.path}
