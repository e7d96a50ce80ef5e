"""The reference trajectory carries the friction each wheel needs, from its own contact forces."""

from __future__ import annotations

import numpy as np

from maggibot.core import model
from maggibot.core.params import Params
from maggibot.numerics import reference
from maggibot.numerics.manoeuvre import Manoeuvre


def test_reference_outputs_have_mu_req_of_their_contact_forces() -> None:
    p, man = Params(mu=0.03), Manoeuvre()
    traj = reference.simulate(p, man.torque_function(p), 2.5, t_eval=np.linspace(0, 2.5, 51))
    out = traj.outputs()
    want = np.array(
        [model.friction_use(p, a, b, c) for a, b, c in zip(out["T_P"], out["T_10"], out["T_20"], strict=True)]
    )
    for j, name in enumerate(("mu_req1", "mu_req2", "slip_margin1", "slip_margin2")):
        np.testing.assert_allclose(out[name], want[:, j], rtol=1e-12, atol=0, err_msg=name)
    # start-up of the paper's manoeuvre: the peak need 0.039 exceeds a 0.03 floor
    assert 0.038 < out["mu_req1"].max() < 0.040 and out["slip_margin1"].min() < 0
