"""Generate src/cow_heart/cow_heart/data/aortic_pressure_default.csv (provenance of the default
prescribed aortic pressure). Synthetic: a three-element Windkessel (Westerhof; Z = 0.05,
R = 1.0 mmHg·s/mL, C = 1.5 mL/mmHg) driven by a sin² left-ventricular ejection of 75 mL over
0.30 s, period 1 s, integrated to its periodic state, then mapped affinely to 120/80 mmHg."""
import numpy as np

T, n = 1.0, 1000
t = np.arange(n) * T / n
ts = 0.30
q = np.where(t < ts, np.sin(np.pi * t / ts) ** 2, 0.0)
q *= 75.0 / (q.sum() * T / n)
Z, R, C = 0.05, 1.0, 1.5
pc = 80.0
for _ in range(50):                       # cycles to periodic state, explicit Euler substeps
    pw = np.empty(n)
    for i in range(n):
        for _ in range(10):
            pc += (q[i] - pc / R) / C * (T / n / 10)
        pw[i] = pc + Z * q[i]
p = 80.0 + (pw - pw.min()) * (120.0 - 80.0) / (pw.max() - pw.min())
with open("src/cow_heart/cow_heart/data/aortic_pressure_default.csv", "w") as f:
    f.write("# Default prescribed aortic pressure, one cycle, T = 1 s, 120/80 mmHg.\n")
    f.write("# Synthetic (tools/make_default_waveform.py): 3-element Windkessel Z=0.05, R=1.0 "
            "mmHg*s/mL, C=1.5 mL/mmHg driven by a sin^2 ejection of 75 mL over 0.30 s, "
            "mapped affinely to 80-120 mmHg.\n")
    f.write("time_s,pressure_mmHg\n")
    for ti, pi in zip(t, p):
        f.write(f"{ti:.4f},{pi:.6f}\n")
print("mean", p.mean(), "min", p.min(), "max", p.max())
