"""Tables 2 and 4 of the paper, as printed, with the precision they were printed at.

The values are kept as the printed strings so each number knows its own rounding: 0.0036
stands for anything in [0.00355, 0.00365), which for the two-digit tyre deflections is
wider than 1 %. A comparison must allow that half-unit (see `PaperValue.agrees`).
"""

from __future__ import annotations

from dataclasses import dataclass
from decimal import Decimal

QUANTITIES = ("sprung_accel_m_per_s2", "suspension_deflection_m", "tyre_deflection_m",
              "actuator_force_n")


@dataclass(frozen=True)
class PaperValue:
    """A number as the paper prints it, with the resolution of its last digit and its source."""

    text: str  # as printed
    value: float
    resolution: float  # one unit of the last printed digit
    source: str

    def agrees(self, measured: float, *, relative_tolerance: float) -> bool:
        """Within the relative tolerance, or within the paper's own rounding half-unit."""
        allowed = max(relative_tolerance * abs(self.value), 0.5 * self.resolution)
        return abs(measured - self.value) <= allowed


# Columns per (controller, delay_ms): rows for m_s = 256, 320, 384 kg; each row in the order
# of QUANTITIES; None where the paper prints a dash.
_PASSIVE = {256: ("5.2255", "0.0681", "0.0070", None),
            320: ("4.8756", "0.0799", "0.0080", None),
            384: ("4.4959", "0.0889", "0.0087", None)}
_TABLES = {
    "Table 2": {
        ("state", 0): {256: ("2.5649", "0.0481", "0.0036", "687.05"),
                       320: ("2.4700", "0.0533", "0.0042", "706.18"),
                       384: ("2.3771", "0.0578", "0.0048", "708.42")},
        ("state", 50): {256: ("2.6043", "0.0396", "0.0038", "705.94"),
                        320: ("2.5978", "0.0446", "0.0046", "742.23"),
                        384: ("2.5570", "0.0502", "0.0052", "766.46")},
    },
    "Table 4": {
        ("output", 0): {256: ("2.7887", "0.0465", "0.0040", "650.87"),
                        320: ("2.6073", "0.0518", "0.0045", "694.34"),
                        384: ("2.4723", "0.0561", "0.0050", "712.87")},
        ("output", 50): {256: ("2.8675", "0.0380", "0.0042", "669.88"),
                         320: ("2.7631", "0.0438", "0.0048", "738.29"),
                         384: ("2.6776", "0.0489", "0.0055", "780.75")},
    },
}


def _parse(text: str | None, source: str) -> PaperValue | None:
    if text is None:
        return None
    exponent = Decimal(text).as_tuple().exponent
    return PaperValue(text, float(text), float(Decimal(1).scaleb(exponent)), source)


def paper_peaks(controller: str, *, delay_s: float, sprung_mass_kg: float,
                spec_name: str | None = None) -> dict[str, PaperValue | None] | None:
    """The printed bump peaks for this case, or None when the case is not in Tables 2/4.

    Active rows hold only for the published gains (spec_name "paper-state-feedback" /
    "paper-output-feedback"); passive rows for any delay (no actuator).
    """
    mass = int(sprung_mass_kg) if float(sprung_mass_kg).is_integer() else None
    if mass not in _PASSIVE:
        return None
    if controller == "passive":
        row = zip(QUANTITIES, _PASSIVE[mass], strict=True)
        return {q: _parse(v, "paper Tables 2/4, passive") for q, v in row}
    if spec_name not in ("paper-state-feedback", "paper-output-feedback"):
        return None
    delay_ms = round(delay_s * 1e3, 9)
    for table, columns in _TABLES.items():
        key = (controller, delay_ms)
        if key in columns:
            source = f"paper {table}, tau = {int(delay_ms)} ms"
            return {q: _parse(v, source) for q, v in zip(QUANTITIES, columns[key][mass], strict=True)}
    return None
