"""Vehicle parameters of the ego's dynamic bicycle model (report §1, Rajamani ch. 2-3).

Cornering stiffnesses ``cf``/``cr`` are PER TYRE (Rajamani's C_alpha_f, C_alpha_r): the bicycle
model lumps the two tyres of an axle, so the axle forces are F_yf = 2*cf*alpha_f and
F_yr = 2*cr*alpha_r (report eq. 6, Rajamani eq. 2.23).
"""
from __future__ import annotations

from dataclasses import dataclass, replace


@dataclass(frozen=True, slots=True)
class VehicleParams:
    length: float       # m, overall length of the footprint
    width: float        # m, body width without mirrors
    mass: float         # kg, m
    yaw_inertia: float  # kg*m^2, I_z
    lf: float           # m, CoG -> front axle
    lr: float           # m, CoG -> rear axle
    cf: float           # N/rad, cornering stiffness of ONE front tyre (C_alpha_f)
    cr: float           # N/rad, cornering stiffness of ONE rear tyre (C_alpha_r)

    def __post_init__(self) -> None:
        for name in ("length", "width", "mass", "yaw_inertia", "lf", "lr", "cf", "cr"):
            v = getattr(self, name)
            if not (v > 0.0):
                raise ValueError(f"VehicleParams.{name} must be > 0, got {v!r}")
        if self.lf + self.lr >= self.length:
            raise ValueError("wheelbase lf + lr must be shorter than the vehicle length")

    @property
    def wheelbase(self) -> float:
        """L = lf + lr (m)."""
        return self.lf + self.lr

    @property
    def front_offset(self) -> float:
        """Distance CoG -> front bumper along the body axis (m).

        The footprint is centred on the CoG (a scenario's ego x is the CoG and the centre of
        its footprint, docs/formats.md "Frame and units"), so this is length / 2; SUMO's front
        bumper and the referee's rectangle use the same convention."""
        return 0.5 * self.length

    @property
    def rear_offset(self) -> float:
        """Distance CoG -> rear bumper along the body axis (m); length / 2, see front_offset."""
        return 0.5 * self.length


# Volvo S60, 2nd generation (2010-2018), the car of the report (§1: "All the dimensions used in
# our examples are taken from the Volvo S60 car's dimensions"; the report gives no numbers).
_S60_WHEELBASE = 2.776  # m, Volvo S60 II manufacturer spec sheet (wheelbase 2776 mm)
# Static front axle load share ~58 % (typical of a transverse-engine FWD mid-size sedan; an
# ASSUMPTION, not a measured S60 value). Moment balance: lf = L * (rear share) = L * 0.42.
_S60_LF = 0.42 * _S60_WHEELBASE  # m, = 1.166

PRESETS: dict[str, VehicleParams] = {
    "volvo_s60": VehicleParams(
        length=4.63,   # m, S60 II spec sheet: 4628-4635 mm depending on year
        width=1.87,    # m, S60 II spec sheet: 1865 mm without mirrors
        mass=1700.0,   # kg, S60 II kerb weight 1530-1750 kg by engine + ~75 kg driver, rounded
        # kg*m^2: NOT a published S60 value. Rajamani's mid-size sedan example (2nd ed., ch. 3
        # lateral-control simulations: m = 1573 kg, Iz = 2873 kg*m^2, lf = 1.1 m, lr = 1.58 m,
        # values as recalled, not re-checked against the book here) scaled by m*L^2 gives
        # ~3330; the common estimate Iz ~ m*lf*lr gives ~3190. Rounded to 3200.
        yaw_inertia=3200.0,
        lf=_S60_LF,                   # m, from the assumed 58/42 axle load split above
        lr=_S60_WHEELBASE - _S60_LF,  # m, = 1.610
        # N/rad per tyre: Rajamani's example value (Cαf = Cαr = 80000 N/rad, same recollection
        # caveat as above), typical of passenger-car tyres (~50-100 kN/rad). With lr > lf this
        # gives an understeering car, K_v ~ 1.7e-3 rad/(m/s^2), characteristic speed ~40 m/s.
        cf=80000.0,
        cr=80000.0,
    ),
}


def vehicle_params(preset: str, **overrides: float) -> VehicleParams:
    """The preset's parameters, with fields replaced by ``overrides`` (e.g. mass=1800.0).

    Raises KeyError naming the preset if it is unknown, TypeError for an unknown field.
    """
    try:
        base = PRESETS[preset]
    except KeyError:
        raise KeyError(
            f"unknown vehicle preset {preset!r}; known presets: {sorted(PRESETS)}"
        ) from None
    if not overrides:
        return base
    unknown = set(overrides) - set(VehicleParams.__dataclass_fields__)
    if unknown:
        raise TypeError(f"unknown VehicleParams field(s): {sorted(unknown)}")
    return replace(base, **{k: float(v) for k, v in overrides.items()})
