"""With the default dt rule no extension diverges for h in [1/60, 1/10], hdx in [2, 512/15]."""
import numpy as np
import pytest

import sphcore
from sphcore import RunParams, extensions

CORNERS = [(1 / 10, 2), (1 / 10, 512 / 15), (1 / 60, 2), (1 / 60, 512 / 15), (1 / 30, 8)]


@pytest.mark.slow
@pytest.mark.parametrize("scheme", ["eulerian", "continuous"])
@pytest.mark.parametrize("h, hdx", CORNERS, ids=[f"h1/{round(1 / h)}-hdx{hdx:g}" for h, hdx in CORNERS])
def test_no_extension_diverges_with_the_default_dt(scheme, h, hdx):
    for ext in extensions.REGISTRY:
        r = sphcore.run(RunParams(scheme=scheme, extension=ext, h=h, hdx=hdx))
        # continuous TAK is singular after one step; TAKR keeps u* exactly and converges at step 1
        expected = {"first_step_only", "converged"} if scheme == "continuous" and extensions.get(ext).singular_at_wall \
            else {"converged"}
        assert r.stop_reason in expected, (ext, r.stop_reason, r.dt_bound)
        assert np.all(np.isfinite(r.u)) and np.max(np.abs(r.u)) < 10 * np.max(r.u_exact)


@pytest.mark.parametrize("h", [1 / 10, 1 / 60])
def test_lagrangian_rows_never_diverge_at_hdx_2(h):
    for ext in extensions.REGISTRY:
        r = sphcore.run(RunParams(scheme="lagrangian", extension=ext, h=h, hdx=2, model="rows"))
        assert r.stop_reason == "converged", ext


def test_the_operator_bound_is_what_keeps_tak_stable():
    """TAK at hdx = 512/15 runs at the operator bound; the viscous dt alone blows it up."""
    p = RunParams(scheme="eulerian", extension="TAK", h=1 / 20, hdx=512 / 15, t_max=0.05)
    safe = sphcore.run(p)
    unsafe = sphcore.run(p.replace(stability_bound=False))
    assert safe.dt_bound == "operator" and safe.stop_reason == "converged"
    assert unsafe.dt_bound == "viscous" and unsafe.stop_reason == "diverged"
    # d_b/d_a makes the wall rows stiffer: Gershgorin radius 10x the interior one (3.2e4 vs 3.2e3
    # at h = 1/20), dt 5.6x below the viscous dt that is fine for ASM
    assert unsafe.dt / safe.dt > 5
