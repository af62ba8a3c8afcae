"""dmp-teach: teach a robot arm by demonstration and correct what it learned.

Implements the framework of Karlsson, Robertsson and Johansson, "Autonomous interpretation of
demonstrations for modification of dynamical movement primitives", ICRA 2017.

Layers (see docs/DESIGN.md): ``dmp`` (numerics) ← ``storage`` (records, library) ←
``sim`` (MuJoCo cell) ← ``workflow`` (state machine, session) ← ``ui`` (Textual) ← ``cli``.
"""

__version__ = "0.1.0"
