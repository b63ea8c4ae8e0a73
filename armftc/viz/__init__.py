"""What a user sees of a run: the Rerun recording and its blueprint, the vehicle's shapes,
headless rendering of the chase camera (EGL, OSMesa), H.264 video, the choice of GL backend
and the paper's figures.

May import :mod:`armftc.sim` and the layers below; never :mod:`armftc.campaign` or
:mod:`armftc.apps`.
"""
