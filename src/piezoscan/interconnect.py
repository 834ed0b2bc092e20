"""The closed loop as a python-control interconnect of discrete-time I/O systems.

For users who study the loop with python-control's tools (``input_output_response``,
linearisation around an operating point, ``interconnect`` with blocks of their own): every
block of :mod:`piezoscan.loop` as a named ``control.nlsys`` (linear blocks as ``control.ss``
wrapped in ``nlsys``), connected by signal name. The nonlinear blocks call the same kernels as
the compiled loop, on copies of their states, so the interconnect gives the signals of
:func:`piezoscan.loop.simulate` to rounding; it is about a thousand times slower.
"""

from __future__ import annotations

import control as ct
import numpy as np

from .control.dispatch import controller_step, report_saturation
from .control.registry import RMRAC_MODE
from .control.rmrac import S_EHAT, S_PHI0, S_PHI1, S_PHI2
from .hysteresis import actuator_drive, bouc_wen_step, linearize
from .loop import ControllerChain, LoopConfig
from .stage import amplifier_step, sensor_step


def loop_interconnect(config: LoopConfig):
    """The loop as a python-control ``interconnect`` of discrete-time nonlinear I/O systems.

    Blocks (signals connected by name): shaper (FIR, ``ss``), reference model (eq. 42, ``ss``),
    sensor, controller, linearizer with its observer, amplifier, actuator (``nlsys`` whose
    update and output functions call the library's scalar kernels on copies of their states)
    and stage (``ss`` of the exact ZOH matrices). Exogenous inputs ``x_d``, ``f``, ``noise``;
    outputs the signals of ``SIGNALS[2:]`` (the columns of the compiled loop's output), with
    ``x_m`` named ``xm`` and ``saturated`` named ``sat``.

    Returns
    -------
    (control.InterconnectedSystem, numpy.ndarray)
        The system and its initial state.
    """
    if config.controller == "pid":
        raise ValueError("loop_interconnect does not model the PID's saturation tracking; "
                         "controller must be 'rmrac' or 'open'")
    dt = config.sample_time
    ch = ControllerChain(config)
    taps, r_scale = ch.taps, ch.r_scale
    mode, cp = ch.mode, ch.cp
    lin_on, p_obs, amp_p = ch.lin_on, ch.p_obs, ch.amp_p
    p_act = config.actuator.as_array()
    sens_p = config.sensor.as_array(dt)
    Ad, Bd = config.stage.discretize(dt)
    x0 = {}

    def linear(name, A, B, C, D, inputs, outputs):
        sys_ = ct.nlsys(ct.ss(A, B, C, D, dt), inputs=inputs, outputs=outputs, dt=dt,
                        name=name)
        x0[name] = np.zeros(np.shape(A)[0])
        return sys_

    nt = taps.shape[0]
    if nt > 1:  # state: the previous nt-1 inputs
        A = np.eye(nt - 1, k=-1)
        B = np.zeros((nt - 1, 1))
        B[0, 0] = 1.0
        shaper = linear("shaper", A, B, taps[None, 1:] / r_scale, [[taps[0] / r_scale]],
                        ["x_d"], ["r"])
    else:
        shaper = ct.nlsys(None, lambda t, x, u, p: u * (taps[0] / r_scale), inputs=["x_d"],
                          outputs=["r"], dt=dt, name="shaper")
    refmodel = linear("reference", ch.Adm, ch.Bdm[:, :1], np.eye(2), np.zeros((2, 1)),
                      ["r"], ["xm", "xm_dot"])
    stage = linear("stage", Ad, Bd, [[1.0, 0.0]], [[0.0, 0.0]], ["v", "f"], ["x"])

    def sensor_upd(t, s, u, p):
        s = s.copy()
        sensor_step(sens_p, s, u[0], u[1])
        return s

    def sensor_out(t, s, u, p):
        return np.array([sensor_step(sens_p, s.copy(), u[0], u[1])])

    sensor = ct.nlsys(sensor_upd, sensor_out, inputs=["x", "noise"], outputs=["y"],
                      states=2, dt=dt, name="sensor")
    x0["sensor"] = np.zeros(2)

    def ctrl_eval(s, u):
        s = s.copy()
        v = controller_step(mode, cp, s, u[0], u[1], u[2], u[3], dt)
        return s, v

    def ctrl_upd(t, s, u, p):
        s, _ = ctrl_eval(s, u)
        # RMRAC or open loop (checked above): the applied voltage is not needed.
        report_saturation(mode, cp, s, u[4] > 0.5, 0.0, dt)
        return s

    def ctrl_out(t, s, u, p):
        s, v = ctrl_eval(s, u)
        if mode == RMRAC_MODE:
            return np.array([v, s[S_PHI0], s[S_PHI1], s[S_PHI2], s[S_EHAT]])
        return np.array([v, 0.0, 0.0, 0.0, 0.0])

    cs0 = ch.cs.copy()
    ctrl = ct.nlsys(ctrl_upd, ctrl_out, inputs=["r", "xm", "xm_dot", "y", "sat"],
                    outputs=["u", "phi0", "phi1", "phi2", "e_hat"], states=cs0.shape[0],
                    dt=dt, name="controller")
    x0["controller"] = cs0

    def lin_upd(t, s, u, p):
        s = s.copy()
        if lin_on:
            bouc_wen_step(p_obs, s, u[1], dt)
        return s

    def lin_out(t, s, u, p):
        u_ff = linearize(p_obs, s, u[0]) if lin_on else u[0]
        return np.array([u_ff, lin_upd(t, s, u, p)[0]])

    lin = ct.nlsys(lin_upd, lin_out, inputs=["u", "u_a"], outputs=["u_ff", "h_hat"],
                   states=2, dt=dt, name="linearizer")
    x0["linearizer"] = np.zeros(2)

    def amp_out(t, s, u, p):
        u_a, sat = amplifier_step(amp_p, u[0])
        return np.array([u_a, 1.0 if sat else 0.0])

    amp = ct.nlsys(None, amp_out, inputs=["u_ff"], outputs=["u_a", "sat"], dt=dt,
                   name="amplifier")

    def act_upd(t, s, u, p):
        s = s.copy()
        bouc_wen_step(p_act, s, u[0], dt)
        return s

    def act_out(t, s, u, p):
        return np.array(actuator_drive(p_act, s.copy(), u[0], dt))

    act = ct.nlsys(act_upd, act_out, inputs=["u_a"], outputs=["h", "v"], states=2, dt=dt,
                   name="actuator")
    x0["actuator"] = np.zeros(2)

    blocks = [sensor, shaper, refmodel, ctrl, lin, amp, act, stage]
    outlist = ["r", "xm", "x", "y", "u", "u_a", "h", "h_hat", "phi0", "phi1", "phi2",
               "e_hat", "sat"]
    loop = ct.interconnect(blocks, inplist=["x_d", "f", "noise"], outlist=outlist, dt=dt,
                           name="piezoscan_loop")
    X0 = np.concatenate([x0.get(b.name, np.zeros(0)) for b in blocks])
    return loop, X0


def run_interconnect(config: LoopConfig, x_d: np.ndarray, system=None) -> np.ndarray:
    """Output array (n x 13, the columns of ``SIGNALS[2:]``) of the python-control loop.

    Parameters
    ----------
    config : LoopConfig
        The run's configuration (controller "rmrac" or "open").
    x_d : ndarray
        Desired displacement at the control rate, m.
    system : tuple, optional
        ``loop_interconnect(config)``, when it is already built.
    """
    loop, X0 = system if system is not None else loop_interconnect(config)
    n = len(x_d)
    T = np.arange(n) * config.sample_time
    U = np.vstack([x_d, np.zeros(n), config.sensor.noise(n)])
    resp = ct.input_output_response(loop, T, U, X0)
    return np.asarray(resp.outputs).T
