"""The patched bare-airframe F-16 aircraft folder and FDM loading.

Holds the textual patches to JSBSim's shipped ``f16.xml`` (roll and yaw override switches
gated by ``fcs/fbw-override``, see the package docstring), the writer of the patched
``f16/`` folder (``write_patched_aircraft``; a ``ModelSession`` owns the temporary folder it is
written to, ``ModelSession.jsbsim_aircraft_dir``) and ``new_fdm``, which loads it into a fresh,
quiet ``FGFDMExec``.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

from flightval.errors import InputError
from flightval.models.jsbsim_f16.conversions import quiet_stdout

os.environ.setdefault("JSBSIM_DEBUG", "0")
import jsbsim  # JSBSIM_DEBUG must be set before this import

if TYPE_CHECKING:
    from flightval.models.session import ModelSession


# --------------------------------------------------------------------------- patched aircraft
_ROLL_ANCHOR = "    <output>fcs/left-aileron-pos-norm</output>\n   </kinematic>\n"
_ROLL_PATCH = """
   <!-- flightval bare-airframe patch: with fcs/fbw-override = 1 the aerodynamic aileron
        follows the rate-limited command instead of the roll-rate PID -->
   <pure_gain name="fcs/flightval-aileron-bare-rad">
    <input>fcs/left-aileron-pos-norm</input>
    <gain>0.375</gain>
   </pure_gain>
   <switch name="fcs/flightval-aileron-select-rad">
    <default value="fcs/aileron-pos-rad"/>
    <test value="fcs/flightval-aileron-bare-rad">
     fcs/fbw-override == 1
    </test>
    <output>fcs/aileron-pos-rad</output>
   </switch>
"""
_YAW_PID_ANCHOR = (
    "    <max>1</max>\n     </clipto>\n     <output>fcs/rudder-pos-norm</output>\n   </pid>\n"
)
_YAW_PID_PATCH = "    <max>1</max>\n     </clipto>\n   </pid>\n"
_YAW_ANCHOR = '   <kinematic name="fcs/rudder-position">\n    <input>fcs/yaw-scheduler</input>\n'
_YAW_PATCH = """   <!-- flightval bare-airframe patch: with fcs/fbw-override = 1 the rudder actuator
        gets the rudder command instead of the yaw PID sum -->
   <switch name="fcs/flightval-yaw-select">
    <default value="fcs/yaw-scheduler"/>
    <test value="fcs/rudder-cmd-norm">
     fcs/fbw-override == 1
    </test>
   </switch>
   <kinematic name="fcs/rudder-position">
    <input>fcs/flightval-yaw-select</input>
"""


def _patch_bare_airframe(xml: str) -> str:
    """Return f16.xml with the roll and yaw override switches added (see module docstring)."""
    for anchor in (_ROLL_ANCHOR, _YAW_PID_ANCHOR, _YAW_ANCHOR):
        if xml.count(anchor) != 1:
            raise RuntimeError(
                "JSBSim f16.xml differs from the jsbsim 1.3.3 file this patch was written for: "
                f"anchor {anchor.strip()[:60]!r} found {xml.count(anchor)} times"
            )
    xml = xml.replace(_ROLL_ANCHOR, _ROLL_ANCHOR + _ROLL_PATCH)
    xml = xml.replace(_YAW_PID_ANCHOR, _YAW_PID_PATCH)
    return xml.replace(_YAW_ANCHOR, _YAW_PATCH)


def write_patched_aircraft(root: Path) -> Path:
    """Write JSBSim's shipped ``f16/`` folder with the bare-airframe patch into ``root``.

    Returns
    -------
    root, the folder holding ``f16/``
    """
    src = Path(jsbsim.get_default_root_dir()) / "aircraft" / "f16"
    dst = Path(root) / "f16"
    shutil.copytree(src, dst)
    xml = (src / "f16.xml").read_text()
    (dst / "f16.xml").write_text(_patch_bare_airframe(xml))
    return Path(root)


def patched_aircraft_dir(*, session: ModelSession | None = None) -> Path:
    """Folder holding ``f16/`` with the bare-airframe patch.

    Parameters
    ----------
    session : the session owning the folder (built once per session, removed by its
        ``close()``); None: a new temporary folder that the caller owns and removes
    """
    if session is not None:
        return session.jsbsim_aircraft_dir()
    return write_patched_aircraft(Path(tempfile.mkdtemp(prefix="flightval-jsbsim-")))


def new_fdm(
    dt_s: float, aircraft: str | Path = "f16", *, session: ModelSession | None = None
) -> jsbsim.FGFDMExec:
    """A fresh FGFDMExec with the patched bare-airframe F-16 loaded, quiet.

    Parameters
    ----------
    dt_s : integration step [s]
    aircraft : JSBSim aircraft name (only 'f16')
    session : the session whose patched aircraft folder is loaded (None: a private session
        for this call; the folder is only read while the model loads)
    """
    if Path(str(aircraft)).name != "f16":
        raise InputError(f"--aircraft {aircraft!r}: the JSBSim backend supports: f16")
    if session is None:
        from flightval.models.session import ModelSession

        with ModelSession() as private:
            return new_fdm(dt_s, aircraft, session=private)
    with quiet_stdout():
        fdm = jsbsim.FGFDMExec(str(jsbsim.get_default_root_dir()))
        fdm.set_debug_level(0)
        fdm.set_aircraft_path(str(session.jsbsim_aircraft_dir()))
        loaded = fdm.load_model("f16")
    if not loaded:
        raise RuntimeError("JSBSim could not load the patched f16 model")
    fdm.set_dt(dt_s)
    fdm.disable_output()
    return fdm
