"""LOLA layouts: the overview and one per experiment of Sygulla & Rixen (2020)."""
from __future__ import annotations

import rerun.blueprint as rrb

from layouts.common import FEET, blueprint, events, feet2d, per_foot, robot3d, series


def inclination() -> rrb.Vertical:
    return rrb.Vertical(series("sagittal inclination φy [rad]", "torso/incl/sagittal"),
                        series("frontal inclination φx [rad]", "torso/incl/frontal"))


def forces() -> rrb.Vertical:
    return rrb.Vertical(per_foot("F_z", "F_z [N]"), per_foot("T_x", "T_x [N m]"), per_foot("T_y", "T_y [N m]"),
                        name="forces")


def contact_codes() -> rrb.Vertical:
    return rrb.Vertical(per_foot("code", "contact code (raw, enhanced)"), per_foot("pads", "pad switches"),
                        name="contact states")


def v_matrices() -> rrb.Vertical:
    return rrb.Vertical(
        rrb.Horizontal(*[rrb.TensorView(name=f"V {f}", origin=f"/feet/{f}/V/matrix") for f in FEET]),
        per_foot("V/elements", "V elements"), name="V_f")


def com() -> rrb.Vertical:
    return rrb.Vertical(series("Δz̈_c [m/s²]", "com/ddz_c"), series("CoM height [m]", "com/height"),
                        series("Δz_c, the method's CoM offset [m]", "com/offset"),
                        series("desired CoP [m]", "com/cop_desired"), series("ΔT_CoM [N m]", "torso/delta_T_com"),
                        name="CoM")


def overview() -> rrb.Blueprint:
    main = rrb.Horizontal(rrb.Vertical(robot3d(), events(), row_shares=[3, 1]),
                          rrb.Vertical(inclination(), per_foot("F_z", "F_z [N]")), name="overview")
    blending = rrb.Vertical(per_foot("a_ec", "a_ec"), per_foot("b", "b_f"), per_foot("rho", "ρ"),
                            per_foot("ec_window", "early-contact window"), per_foot("ec_detected", "early contact"),
                            name="blending")
    control = rrb.Vertical(per_foot("dw", "Δw"), per_foot("force_error", "force error"),
                           per_foot("cop", "CoP (foot frame) [m]"), name="controller outputs")
    contact = rrb.Vertical(contact_codes(), feet2d(), name="contact")
    timing = rrb.Vertical(series("controller step [us]", "timing/controller_step"),
                          series("gait phase", "gait/phase"), name="timing")
    return blueprint(main, forces(), contact, blending, control, v_matrices(), com(), timing)


def early_contact() -> rrb.Blueprint:
    """Figs 7-8: torso inclination; desired and measured contact forces with a_ec at an early contact."""
    fig7 = rrb.Horizontal(rrb.Vertical(robot3d(), events()), inclination(), name="Fig. 7 inclination")
    fig8 = rrb.Vertical(per_foot("F_z", "F_z [N]"), per_foot("a_ec", "a_ec"), per_foot("ec_window", "window"),
                        per_foot("ec_detected", "detected"), per_foot("b", "b_f"), name="Fig. 8 contact forces")
    return blueprint(fig7, fig8, contact_codes(), forces())


def heel_only() -> rrb.Blueprint:
    """Figs 12-14: raw and enhanced contact states, inclination, controller outputs (heel-only foothold)."""
    fig12 = rrb.Vertical(contact_codes(), feet2d(), name="Fig. 12 contact states")
    fig13 = rrb.Horizontal(rrb.Vertical(robot3d(), events()), inclination(), name="Fig. 13 inclination")
    fig14 = rrb.Vertical(per_foot("dw", "Δw (force control output)"), per_foot("T_y", "T_y [N m]"),
                         per_foot("V/elements", "V elements"), name="Fig. 14 controller outputs")
    return blueprint(fig12, fig13, fig14, v_matrices(), forces())


def toe_only() -> rrb.Blueprint:
    """Fig. 17: torso inclination with a toe-only foothold."""
    fig17 = rrb.Horizontal(rrb.Vertical(robot3d(), feet2d()), inclination(), name="Fig. 17 inclination")
    return blueprint(fig17, rrb.Vertical(contact_codes(), per_foot("dw", "Δw"), name="contact"), forces())


def step_down() -> rrb.Blueprint:
    """Fig. 16: an unexpected step down: inclination, normal forces, CoM acceleration and height."""
    fig16 = rrb.Horizontal(rrb.Vertical(robot3d(), events()), rrb.Vertical(
        series("sagittal inclination φy [rad]", "torso/incl/sagittal"), per_foot("F_z", "F_z [N]"),
        series("Δz̈_c [m/s²]", "com/ddz_c"), series("CoM height [m]", "com/height"),
        series("Δz_c [m]", "com/offset")), name="Fig. 16 step down")
    return blueprint(fig16, forces(), com(), contact_codes())


def uneven() -> rrb.Blueprint:
    """Walking over uneven terrain: the robot, inclination, forces and contact states side by side."""
    main = rrb.Horizontal(rrb.Vertical(robot3d(), events()), rrb.Vertical(inclination(),
                                                                         per_foot("F_z", "F_z [N]")), name="uneven")
    return blueprint(main, rrb.Vertical(contact_codes(), feet2d(), name="contact"), forces(), com())


EXPERIMENTS = {"early_contact": early_contact, "heel_only": heel_only, "toe_only": toe_only,
               "step_down": step_down, "uneven": uneven}
