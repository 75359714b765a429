"""Names and units of channels, swept parameters and metrics, in the paper's words
(channel table in engine/simulate.h, keys in studies/cases/paper.yaml, MODEL.md §6-7)."""
import re
from dataclasses import dataclass

STIFFNESS = "N/m$^{1.5}$"

# channel -> (quantity, detail, unit); the quantity names the axis, the detail the line
CHANNELS = {
    "t": ("Time", "", "s"),
    "phi_in": ("Input shaft angle", "", "rad"),
    "omega_in": ("Input shaft speed", "", "rad/s"),
    "phi_out": ("Output shaft angle", "", "rad"),
    "omega_out": ("Output shaft speed", "", "rad/s"),
    "torque_in": ("Input torque", "", "N m"),
    "torque_out": ("Output torque", "", "N m"),
    "housing_moment": ("Housing moment", "", "N m"),
    "power_in": ("Input power", "", "W"),
    "power_out": ("Output power", "", "W"),
    "power_dissipated": ("Dissipated power", "", "W"),
    "energy_elastic": ("Contact elastic energy", "all contacts", "J"),
    "energy_dissipated": ("Dissipated energy", "all contacts, from t = 0", "J"),
    "energy_kinetic": ("Kinetic energy", "", "J"),
    "penetration_ext_max": ("Penetration", "external sleeves, largest", "m"),
    "penetration_int_max": ("Penetration", "internal sleeves, largest", "m"),
    "force_ext_max": ("Force", "external sleeves, largest", "N"),
    "force_int_max": ("Force", "internal sleeves, largest", "N"),
    "power_damping": ("Damping power", "the damping term alone", "W"),
}

# per-pair channel field -> (quantity, unit)
PAIR_FIELDS = {
    "fn": ("Normal force", "N"),
    "penetration": ("Penetration", "m"),
    "stiffness": ("Contact stiffness", STIFFNESS),
    "vn": ("Relative velocity of the contact points", "m/s"),
    "elastic": ("Contact elastic energy", "J"),
    "dissipated": ("Dissipated energy", "J"),
    "damping": ("Damping energy", "J"),
}

# unit -> the quantity that names an axis shared by several channels
UNIT_QUANTITY = {"N m": "Torque", "N": "Force", "m": "Penetration", "J": "Energy", "W": "Power",
                 "rad": "Angle", "rad/s": "Angular speed", "m/s": "Relative velocity",
                 STIFFNESS: "Contact stiffness", "s": "Time"}

# swept key -> (name, symbol for legends, unit)
PARAMETERS = {
    "profile.points": ("Number of profile points N", "N", ""),
    "profile.fd_step": ("Derivative increment h", "h", "rad"),
    "profile.bisection_tol": ("Bisection tolerance", "tol", "rad"),
    "profile.discretization": ("Discretization", "", ""),
    "profile.curvature": ("Curvature method", "", ""),
    "profile.fd_precision": ("Derivative precision", "", ""),
    "profile.circle3_precision": ("Three-point circle precision", "", ""),
    "contact.law": ("Contact law", "", ""),
    "contact.exponent": ("Force exponent p", "p", ""),
    "contact.damping": ("Contact damping C", "C", "N s/m"),
    "contact.damping_depth": ("Damping depth d_max", "d_max", "m"),
    "contact.restitution": ("Coefficient of restitution", "e", ""),
    "contact.friction.mu": ("Friction coefficient", "mu", ""),
    "stiffness.model": ("Stiffness model", "", ""),
    "stiffness.r_max": ("Bound on the curvature radius R_max", "R_max", "m"),
    "stiffness.k_min": ("Lower stiffness bound K_min", "K_min", STIFFNESS),
    "stiffness.k_max": ("Upper stiffness bound K_max", "K_max", STIFFNESS),
    "stiffness.constant": ("Constant contact stiffness", "K", STIFFNESS),
    "drive.speed_rpm": ("Input speed", "n", "rpm"),
    "drive.ramp_time": ("Ramp time", "t_ramp", "s"),
    "load.torque": ("Load torque", "T", "N m"),
    "solver.integrator": ("Integrator", "", ""),
    "solver.dt": ("Time step", "dt", "s"),
    "solver.rtol": ("Relative tolerance", "rtol", ""),
    "solver.state_precision": ("State precision", "", ""),
    "solver.drift_control": ("Drift control", "", ""),
    "gearbox.eccentricity": ("Eccentricity e", "e", "m"),
    "gearbox.backlash.equidistant": ("Equidistant modification dq", "dq", "m"),
    "gearbox.backlash.offset": ("Offset modification dRp", "dRp", "m"),
}

# metric -> (label, unit): from the database's metric_definitions (the engine's metric
# table, engine/metrics.cpp), registered when a database is opened.
METRICS = {}


def register_metrics(definitions):
    """definitions: {name: (label, unit, meaning)}, as queries.metric_definitions gives."""
    METRICS.update({name: (label, unit) for name, (label, unit, _) in definitions.items()})

_PAIR = re.compile(r"(fn|penetration|stiffness|vn|elastic|dissipated|damping)_w(\d)_(i?)(\d+)$")
_SLEEVE = re.compile(r"force_(ext|int)_(\d+)$")


@dataclass
class ChannelLabel:
    quantity: str  # "Normal force"
    detail: str  # "wheel 1, external sleeve 03" or ""
    unit: str

    def name(self):
        return self.quantity + (f", {self.detail}" if self.detail else "")

    def full(self):
        return with_unit(self.name(), self.unit)


def with_unit(text, unit):
    return f"{text} [{unit}]" if unit else text


def channel_label(name):
    if name in CHANNELS:
        return ChannelLabel(*CHANNELS[name])
    m = _PAIR.match(name)
    if m:
        field, wheel, internal, k = m.groups()
        quantity, unit = PAIR_FIELDS[field]
        sleeve = "internal" if internal else "external"
        return ChannelLabel(quantity, f"wheel {wheel}, {sleeve} sleeve {k}", unit)
    m = _SLEEVE.match(name)
    if m:
        sleeve = "external" if m.group(1) == "ext" else "internal"
        return ChannelLabel("Force", f"{sleeve} sleeve {m.group(2)}", "N")
    return ChannelLabel(name, "", "")


def axis_label(names):
    """The y label of an axis showing these channels (all of one unit), as the paper's
    "Output torque [N m]": the quantity; the details go to the legend."""
    labels = [channel_label(n) for n in names]
    quantities = {lb.quantity for lb in labels}
    quantity = quantities.pop() if len(quantities) == 1 else UNIT_QUANTITY.get(
        labels[0].unit, "Value")
    return with_unit(quantity, labels[0].unit)


def plain(text):
    """A label without matplotlib's math markup, for HTML: N/m$^{1.5}$ -> N/m^1.5."""
    return re.sub(r"\$\^\{([^}]*)\}\$", r"^\1", text)


def parameter_column(key):
    """A swept key's column in the views v_<study> (dots become _, db/results.cpp)."""
    return key.replace(".", "_")


def parameter_label(key):
    name, _, unit = PARAMETERS.get(key, (key, "", ""))
    return with_unit(name, unit)


def value_text(value):
    """A swept value as text: numbers by %g, an unset optional key (SQL NULL) as 'none'."""
    if value is None:
        return "none"
    return f"{value:g}" if isinstance(value, (int, float)) and not isinstance(value, bool) \
        else str(value)


def parameter_value(key, value):
    """'C = 300 N s/m' for a legend; 'K_max = none' for an unset optional key."""
    name, symbol, unit = PARAMETERS.get(key, (key, key, ""))
    return f"{symbol or key} = {value_text(value)}" + (
        f" {unit}" if unit and value is not None else "")


def metric_label(name):
    return with_unit(*METRICS.get(name, (name, "")))


_NUMBERED = re.compile(r"(.*_)(i?)(\d+)$")


def compress_names(names):
    """['fn_w1_01', ..., 'fn_w1_16'] -> ['fn_w1_01..16']: runs of numbered names shortened."""
    out, run = [], None  # run: (prefix, marker, first, last, width)
    for name in names:
        m = _NUMBERED.match(name)
        if m and run and run[:2] == (m.group(1), m.group(2)) and int(m.group(3)) == run[3] + 1:
            run = (*run[:3], int(m.group(3)), run[4])
            continue
        if run:
            out.append(_run_text(run))
            run = None
        if m:
            run = (m.group(1), m.group(2), int(m.group(3)), int(m.group(3)), len(m.group(3)))
        else:
            out.append(name)
    if run:
        out.append(_run_text(run))
    return out


def _run_text(run):
    prefix, marker, first, last, width = run
    head = f"{prefix}{marker}{first:0{width}d}"
    return head if first == last else f"{head}..{marker}{last:0{width}d}"
