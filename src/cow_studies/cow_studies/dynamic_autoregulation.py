"""Dynamic autoregulation tests (`cow autoregulation --dynamic [--impaired] --out DIR`,
``cowsim.dynamic_autoregulation``): the dynamic CAM (cow_cam.dynamic) on the scenario's network,
0D, driven by a mean-arterial-pressure series, with the MCA velocity as the response.

* Thigh-cuff test (Aaslid et al. 1989, Stroke 20:45): MAP steady for ``REST_S`` s, then a
  sudden drop of ``CUFF_DROP_MMHG`` recovering exponentially with ``CUFF_RECOVERY_S`` (the
  shape of the deflation transient); the ARI is the Tiecks grade that fits the velocity over
  the ``FIT_S`` s after the release (cow_studies.dynamic_indices.fit_ari).
* Spontaneous fluctuations: MAP plus band-limited noise (0.01–0.45 Hz, SD ``NOISE_SD_MMHG``,
  a fixed seed) for ``SPONT_S`` s; transfer-function gain (normalised, % per %), phase and
  coherence in the CARNet bands (dynamic_indices.transfer_function).

The velocity is the right MCA's (RMCA, else the first MCA segment) cycle-mean flow over its
lumen area, cm/s. Writes DIR/dynamic.json ({"ari", "tfa": {VLF|LF|HF: {gain, phase_deg,
coherence}}, …}), DIR/thigh_cuff.csv, DIR/spontaneous.csv and DIR/figures/dynamic.png."""
from __future__ import annotations

import json
import os
import sys

import numpy as np

from cow_interfaces.errors import ConfigError

MAP_MMHG = 90.0
REST_S, CUFF_DROP_MMHG, CUFF_RECOVERY_S, FIT_S, CUFF_TOTAL_S, CUFF_DT_S = (
    20.0, 20.0, 8.0, 30.0, 80.0, 0.25)
SPONT_S, SPONT_DT_S, NOISE_SD_MMHG, NOISE_BAND_HZ, SEED = 600.0, 0.5, 4.0, (0.01, 0.45), 2016


def thigh_cuff_pressure(map0=MAP_MMHG, dt=CUFF_DT_S):
    t = np.arange(0.0, CUFF_TOTAL_S, dt)
    drop = CUFF_DROP_MMHG * np.exp(-np.clip(t - REST_S, 0.0, None) / CUFF_RECOVERY_S)
    return t, np.where(t < REST_S, map0, map0 - drop)


def spontaneous_pressure(map0=MAP_MMHG, dt=SPONT_DT_S, duration=SPONT_S, seed=SEED):
    from scipy import signal

    n = int(round(duration / dt))
    x = np.random.default_rng(seed).normal(0.0, 1.0, n)
    b, a = signal.butter(2, NOISE_BAND_HZ, btype="band", fs=1.0 / dt)
    noise = signal.filtfilt(b, a, x)
    return np.arange(n) * dt, map0 + NOISE_SD_MMHG * noise / noise.std()


def _model(scenario):
    from cow_cam.conversions import beds_from_topology
    from cow_network.build import network_for
    from cow_coordinator.scenario import load_scenario
    from cow_network.conversions import outlets
    from cow_network.model import NetworkModel

    scen = load_scenario(scenario)
    net = network_for(scen.anatomy, where=scen.path)
    model = NetworkModel(net)
    beds = beds_from_topology(outlets(net), scen.cam.territories, f"{scen.path}: cam")
    mca = [s for s in net.segments if s.label == "RMCA"] or [
        s for s in net.segments if s.label in ("LMCA",)]
    if not mca:
        raise ConfigError(f"autoregulation --dynamic: network '{net.name}' has no RMCA or LMCA "
                          f"segment whose velocity to report")
    return scen, model, beds, mca[0]


def dynamic_autoregulation(scenario="baseline", impaired=False, out=None, map0=MAP_MMHG,
                           spontaneous_s=SPONT_S, stream=None, quiet=True) -> dict:
    """Both tests on ``scenario``'s network; returns what dynamic.json holds."""
    from cow_cam.dynamic import TAU_S, DynamicCam
    from cow_coordinator.velocity import velocity_cm_s
    from cow_studies.dynamic_indices import fit_ari, tiecks_velocity, transfer_function

    stream = stream or sys.stderr
    scen, model, beds, seg = _model(scenario)
    i = model.net.segment_index[seg.id]

    def response(p, dt):
        dyn = DynamicCam(model, beds, map0, impaired=impaired)
        tr = dyn.run(p, dt)
        return velocity_cm_s(tr.segment_flow[:, i], seg.radius), tr

    t_c, p_c = thigh_cuff_pressure(map0)
    v_c, _ = response(p_c, CUFF_DT_S)
    start = int(round(REST_S / CUFF_DT_S))
    ari, _ = fit_ari(p_c, v_c, 1.0 / CUFF_DT_S, start=start,
                     stop=start + int(round(FIT_S / CUFF_DT_S)))
    fit = tiecks_velocity(p_c, 1.0 / CUFF_DT_S, ari, map0=np.mean(p_c[:start]),
                          v0=np.mean(v_c[:start]))
    if not quiet:
        stream.write(f"  thigh cuff: ARI {ari:.1f}\n")
        stream.flush()
    t_s, p_s = spontaneous_pressure(map0, duration=spontaneous_s)
    v_s, _ = response(p_s, SPONT_DT_S)
    bands, spec = transfer_function(p_s, v_s, 1.0 / SPONT_DT_S, normalised=True)
    if not quiet:
        stream.write("  spontaneous: " + ", ".join(
            f"{b} gain {v['gain']:.2f} %/%, phase {v['phase_deg']:.0f}°"
            for b, v in bands.items()) + "\n")
        stream.flush()
    doc = {"scenario": scen.name, "impaired": bool(impaired), "tau_s": TAU_S,
           "map_mmHg": map0, "vessel": seg.label, "ari": ari, "tfa": bands,
           "tfa_units": {"gain": "% per % (normalised)", "phase_deg": "degrees, + velocity "
                         "leads pressure", "coherence": "1"},
           "thigh_cuff": {"rest_s": REST_S, "drop_mmHg": CUFF_DROP_MMHG,
                          "recovery_s": CUFF_RECOVERY_S, "fit_s": FIT_S, "dt_s": CUFF_DT_S,
                          "v_rest_cm_s": float(np.mean(v_c[:start])),
                          "v_min_cm_s": float(np.min(v_c))},
           "spontaneous": {"duration_s": spontaneous_s, "dt_s": SPONT_DT_S,
                           "map_sd_mmHg": NOISE_SD_MMHG, "band_hz": list(NOISE_BAND_HZ),
                           "seed": SEED}}
    if out is not None:
        _write(out, doc, (t_c, p_c, v_c, fit), (t_s, p_s, v_s), spec)
    return doc


def _write(out, doc, cuff, spont, spec):
    import csv

    from cow_studies.figures import dynamic_figure

    os.makedirs(os.path.join(out, "figures"), exist_ok=True)
    with open(os.path.join(out, "dynamic.json"), "w") as f:
        json.dump(doc, f, indent=2)
    for name, cols, head in (("thigh_cuff.csv", cuff, ["t_s", "map_mmHg", "v_cm_s",
                                                        "tiecks_fit_cm_s"]),
                             ("spontaneous.csv", spont, ["t_s", "map_mmHg", "v_cm_s"])):
        with open(os.path.join(out, name), "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(head)
            w.writerows(zip(*[np.round(c, 6) for c in cols]))
    dynamic_figure(doc, cuff, spec, os.path.join(out, "figures", "dynamic.png"))
