"""The paper's scripted endpoint motions (§2.4): unit directions from a contact result."""

from __future__ import annotations

import numpy as np

from ..checks import choice
from ..errors import InputError

#: The three motions of paper §2.4.
MOTIONS = ("tangent", "normal", "bitangent")


def motion_direction(result, kind: str, endpoint: str = "origin") -> np.ndarray:
    """Unit direction of the paper's scripted motions (§2.4), from a contact result.

    ``tangent``: along the cable towards the surface, e_O = (P - O)/|P - O| for
    the origin (the straight segment shortens, the surface segment does
    not change); ``normal``: minus the surface normal at the nearer contact
    point (bends the path around the surface); ``bitangent``: the binormal
    B = T x N there (slides the path along the surface).  For the insertion
    the same with Q, I.
    """
    choice("motion", kind, MOTIONS)
    choice("endpoint", endpoint, ("origin", "insertion"))
    if not result.in_contact:
        raise InputError(f"motion directions need a path in contact with the surface; got status "
                         f"{result.status.value} without contact")
    point = result.entry if endpoint == "origin" else result.exit
    end = result.origin if endpoint == "origin" else result.insertion
    if kind == "tangent":
        d = point.xyz - end
    elif kind == "normal":
        d = -point.normal
    else:
        d = point.binormal
    return d / np.linalg.norm(d)
