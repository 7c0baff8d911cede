"""OSFC hold (Eq. 4.21), PID sign (Sec. 4.2.4), AHC (Eq. 6.18) on the nonlinear fish."""
import math

import numpy as np

from fishocp.applications.steering.scenario import ControllerSpec, SteeringScenario, SubTask
from fishocp.control.pid import AHC, PID
from fishocp.sim.channels import ChannelSpec


def test_osfc_holds_input_between_packets():
    p = SteeringScenario(controllers=(ControllerSpec(kind="osfc"),), channels=(ChannelSpec(rate=0.5),),
                         schedule=(SubTask(math.pi / 4, 10.0),))
    tr = p.run()
    active = np.flatnonzero(tr.subtask >= 0)
    for k in active[1:]:
        if not tr.received[k]:
            assert tr.u_cmd[k] == tr.u_cmd[k - 1]
    assert tr.received.sum() == 5                          # 10 s at 0.5 Hz


def test_pid_and_ahc_steer_toward_reference():
    """Positive bias yaws to smaller psi: both laws give a negative bias for psi < psi_d."""
    pid, ahc = PID(), AHC()
    assert pid.remote_packet(0, -0.5).u < 0 and ahc.remote_packet(0, -0.5).u < 0
