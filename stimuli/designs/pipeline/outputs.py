"""The renderer's outputs, coded with the encoder's transfer tables.

The renderer (:mod:`stimuli.render`) resolves each output on the GPU through a transfer table
it is given; the tables are the encoder's (:mod:`stimuli.encode.colour`, built with
colour-science).  This is where the two meet, so that neither imports the other.
"""

from __future__ import annotations

from stimuli.encode.colour import inverse_table, transfer_table
from stimuli.render.outputs import Output
from visemes.errors import LipstimError


def coded_output(name: str, transfer: str, dtype: str) -> Output:
    """A renderer output: ``transfer`` ``bt709``/``srgb`` with ``uint8``/``uint16`` (code
    values, through :func:`~stimuli.encode.colour.transfer_table`, and for 8 bits its exact
    inverse), or ``linear`` with ``float16``/``float32``."""
    if transfer == "linear":
        if not dtype.startswith("float"):
            raise LipstimError(f"linear output '{name}' must be float16 or float32")
        return Output(name, "linear", dtype)
    if dtype not in ("uint8", "uint16"):
        raise LipstimError(f"{transfer} output '{name}' must be uint8 or uint16, not {dtype}")
    return Output(
        name,
        transfer,
        dtype,
        table=transfer_table(transfer),
        inverse=inverse_table(transfer) if dtype == "uint8" else None,
    )
