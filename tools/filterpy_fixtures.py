#!/usr/bin/env python3
"""Make FilterPy cross-check fixtures (CSV + JSON) in the layout of the shared fixtures, with any
seed, step size and noise values, for `cargo run --example crosscheck_filterpy`.

    python3 tools/filterpy_fixtures.py kf  --seed 7 --dt 0.05 --q 2.5 --r 0.3 --steps 300 --out tests/data/filterpy/kf_cv_seed7
    python3 tools/filterpy_fixtures.py ekf --seed 7 --dt 0.02 --sa 0.8 --sd 0.05 --r 0.7 --steps 300 --out tests/data/filterpy/ekf_bicycle_seed7

Needs `pip install filterpy` (2.0.0). Writes OUT.csv and OUT.csv.json.
"""
import argparse, json
import numpy as np
from filterpy.kalman import KalmanFilter, ExtendedKalmanFilter
from filterpy.common import Q_discrete_white_noise


def kf(a):
    rng = np.random.default_rng(a.seed)
    dt = a.dt
    f = KalmanFilter(dim_x=4, dim_z=2)
    f.F = np.array([[1, dt, 0, 0], [0, 1, 0, 0], [0, 0, 1, dt], [0, 0, 0, 1.0]])
    q = Q_discrete_white_noise(dim=2, dt=dt, var=a.q)
    f.Q = np.block([[q, np.zeros((2, 2))], [np.zeros((2, 2)), q]])
    f.H = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0]])
    f.R = np.eye(2) * a.r ** 2
    x0_hat = np.zeros(4)
    P0 = np.diag([1.0, 100.0, 1.0, 100.0])
    f.x = x0_hat.copy()
    f.P = P0.copy()
    x = np.array([0.0, 10.0, 0.0, 5.0])
    rows = []
    L = np.linalg.cholesky(f.Q + 1e-15 * np.eye(4))
    for k in range(1, a.steps + 1):
        x = f.F @ x + L @ rng.standard_normal(4)
        z = f.H @ x + a.r * rng.standard_normal(2)
        f.predict()
        f.update(z)
        rows.append([k, k * dt, *z, *x, *f.x, *f.P.flatten()])
    cols = ["k", "t", "z_x", "z_y", "true_x", "true_vx", "true_y", "true_vy", "est_x", "est_vx", "est_y", "est_vy"]
    meta = dict(script="tools/filterpy_fixtures.py kf", state=["x", "vx", "y", "vy"], dt=dt, q=a.q, r_sigma=a.r,
                seed=a.seed, steps=a.steps, R=f.R.tolist(), x0_hat=x0_hat.tolist(), P0=P0.tolist())
    return cols, rows, meta


def kf_bicycle(a):
    rng = np.random.default_rng(a.seed)
    dt, lf, lr = a.dt, a.lf, a.lr
    k_ = lr / (lf + lr)

    def step(x, u):
        beta = np.arctan(k_ * np.tan(u[1]))
        return np.array([x[0] + x[2] * np.cos(x[3] + beta) * dt, x[1] + x[2] * np.sin(x[3] + beta) * dt,
                         x[2] + u[0] * dt, x[3] + x[2] / lr * np.sin(beta) * dt])

    def jac(x, u):
        beta = np.arctan(k_ * np.tan(u[1]))
        s, c = np.sin(x[3] + beta), np.cos(x[3] + beta)
        F = np.eye(4)
        F[0, 2], F[0, 3] = c * dt, -x[2] * s * dt
        F[1, 2], F[1, 3] = s * dt, x[2] * c * dt
        F[3, 2] = np.sin(beta) / lr * dt
        db = k_ / np.cos(u[1]) ** 2 / (1 + k_ ** 2 * np.tan(u[1]) ** 2)
        B = np.zeros((4, 2))
        B[2, 0] = dt
        B[:, 1] = db * np.array([-x[2] * s * dt, x[2] * c * dt, 0, x[2] / lr * np.cos(beta) * dt])
        return F, B

    f = ExtendedKalmanFilter(dim_x=4, dim_z=2)
    f.R = np.eye(2) * a.r ** 2
    x0_hat = np.array([0.0, 0.0, 10.0, 0.0])
    P0 = np.diag([1.0, 1.0, 25.0, 0.25])
    f.x, f.P = x0_hat.copy(), P0.copy()
    H = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0]])
    x = np.array([0.0, 0.0, 15.0, 0.0])
    rows = []
    u = np.zeros(2)
    for k in range(1, a.steps + 1):
        u = np.array([0.3 * np.sin(0.05 * k), 0.05 * np.sin(0.02 * k)])
        x = step(x, u)
        z = x[:2] + a.r * rng.standard_normal(2)
        F, B = jac(f.x, u)
        f.F = F
        f.Q = B @ np.diag([a.sa ** 2, a.sd ** 2]) @ B.T
        f.x = step(f.x, u)
        f.P = F @ f.P @ F.T + f.Q
        f.update(z, HJacobian=lambda s: H, Hx=lambda s: H @ s)
        rows.append([k, k * dt, *u, *z, *x, *f.x, *f.P.flatten()])
    cols = ["k", "t", "a_cmd", "delta_cmd", "z_x", "z_y", "true_x", "true_y", "true_v", "true_psi",
            "est_x", "est_y", "est_v", "est_psi"]
    meta = dict(script="tools/filterpy_fixtures.py ekf", state=["x", "y", "v", "psi"], input=["a", "delta"], dt=dt,
                lr=lr, lf=lf, sa=a.sa, sd=a.sd, r_sigma=a.r, seed=a.seed, steps=a.steps, R=f.R.tolist(),
                H=H.tolist(), x0_hat=x0_hat.tolist(), P0=P0.tolist())
    return cols, rows, meta


def main():
    p = argparse.ArgumentParser()
    p.add_argument("kind", choices=["kf", "ekf"])
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("--dt", type=float, default=0.05)
    p.add_argument("--q", type=float, default=2.5)
    p.add_argument("--r", type=float, default=0.3)
    p.add_argument("--sa", type=float, default=0.8)
    p.add_argument("--sd", type=float, default=0.05)
    p.add_argument("--lf", type=float, default=1.2)
    p.add_argument("--lr", type=float, default=1.6)
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--out", required=True)
    a = p.parse_args()
    cols, rows, meta = kf(a) if a.kind == "kf" else kf_bicycle(a)
    cols += [f"p{i}{j}" for i in range(4) for j in range(4)]
    import filterpy
    meta["versions"] = {"filterpy": filterpy.__version__, "numpy": np.__version__}
    with open(a.out + ".csv", "w") as fh:
        fh.write(",".join(cols) + "\n")
        for r in rows:
            fh.write(",".join(repr(float(v)) if i > 0 else str(int(v)) for i, v in enumerate(r)) + "\n")
    with open(a.out + ".csv.json", "w") as fh:
        json.dump(meta, fh, indent=1)


if __name__ == "__main__":
    main()
