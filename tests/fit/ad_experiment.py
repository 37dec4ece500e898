"""The experiment behind docs/fit.md's "AD or derivative-free": renders to converge, both ways.

Fits the Blinn-Phong exponent (kd 0.2, ks 0.8 fixed) to a GGX sphere (roughness 0.3, kd 0.2, no
Fresnel) on the built-in sphere-point by the image MSE:

- derivative-free: brdfkit.fit (coarse log grid, then bounded Brent), one render per evaluation;
- AD: L-BFGS-B on log n, each step one local render whose gradient Dr.Jit's reverse mode gives.
  The model's exponent is made a traced Dr.Jit variable on the instance (its constructor accepts
  plain numbers only), ops.powr is patched to take a traced exponent (it casts to float), and the
  render goes through the integrator's own ``render`` (``mi.render`` drops gradients that do not
  come from scene parameters).  Nothing of this is shipped: it is what AD would need.

    python tests/fit/ad_experiment.py
"""

from __future__ import annotations

import math
import time

import numpy as np


def main():
    from scipy.optimize import minimize

    from brdfkit.backend import mitsuba
    from brdfkit.brdf import from_spec
    from brdfkit.brdf import ops as OPS
    from brdfkit.fit import fit
    from brdfkit.fit.image_space import with_material
    from brdfkit.render.local import LocalRenderer
    from brdfkit.scene import load_scene

    mi = mitsuba()
    import drjit as dr

    def powr(self, base, exponent):  # a traced exponent stays traced
        base = dr.maximum(base, 0.0)
        return dr.select(base > 0, dr.power(base, exponent), 0.0)

    OPS.DrJitOps.powr = powr
    truth_spec = "ggx:roughness=0.3,kd=0.2,fresnel.type=one"
    base = load_scene("sphere-point")
    truth = from_spec({"model": "ggx", "roughness": 0.3, "kd": 0.2, "fresnel": {"type": "one"}})
    ref = LocalRenderer(with_material(base, truth)).render(spp=4, seed=0, aovs=True)
    mask = ref.mask > 0
    target = mi.TensorXf(ref.image)
    weight = mi.TensorXf(np.repeat(mask[..., None], 3, axis=2).astype(np.float32) / mask.sum())
    norm = float(np.sum(ref.image[mask].astype(np.float64) ** 2) / mask.sum())
    bp = from_spec({"model": "blinn-phong", "kd": 0.2, "ks": 0.8, "exponent": 30.0})
    r = LocalRenderer(with_material(base, bp))
    renders = 0

    def loss_and_grad(x):
        nonlocal renders
        renders += 1
        u = mi.Float(float(x[0]))
        dr.enable_grad(u)
        n = dr.exp(u)
        bp.exponent = n
        bp._spec_norm = (n + 2.0) * (n + 4.0) / (8.0 * math.pi * (dr.power(2.0, -n / 2.0) + n))
        img = r.integrator(aovs=False).render(r.mi_scene, sensor=0, seed=0, spp=4, develop=True, evaluate=False)
        loss = dr.sum(weight * dr.square(img - target), axis=None)
        dr.backward(loss)
        return float(loss.array[0]) / norm, np.array([float(dr.grad(u)[0]) / norm])

    t0 = time.perf_counter()
    df = fit("blinn-phong:kd=0.2,ks=0.8", to=truth_spec, space="image")
    t_df = time.perf_counter() - t0
    folk_n = 2.0 / truth.alpha**2 - 2.0
    # the gradient against a central difference of the same loss
    h = 1e-3
    g = loss_and_grad([math.log(30.0)])[1][0]
    fd = (loss_and_grad([math.log(30.0) + h])[0] - loss_and_grad([math.log(30.0) - h])[0]) / (2 * h)
    print(f"d(loss)/d(log n) at n = 30: AD {g:.6g}, central difference {fd:.6g}")
    print(f"derivative-free: n = {df.fitted['exponent']:.5g}, residual {df.residual:.5g}, "
          f"{df.renders} renders, {t_df:.1f} s")
    for start in (folk_n, 30.0):
        renders = 0
        t0 = time.perf_counter()
        res = minimize(loss_and_grad, [math.log(start)], jac=True, method="L-BFGS-B",
                       bounds=[(math.log(1e-2), math.log(1e5))], options={"ftol": 1e-10, "gtol": 1e-10})
        n = math.exp(res.x[0])
        print(f"AD (L-BFGS-B from n = {start:.4g}): n = {n:.5g}, residual {math.sqrt(res.fun):.5g}, "
              f"{renders} renders with gradient, {time.perf_counter() - t0:.1f} s ({res.message})")


if __name__ == "__main__":
    main()
