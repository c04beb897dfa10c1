r"""The sympy derivation of the paper's kinematics (eqs. 1-26) and the check of the printed text.

* :mod:`labkit.symbolic.dh` -- symbols, eqs. (1)-(3) built from the DH table;
* :mod:`labkit.symbolic.serial` -- eq. (3)'s product for any arm (:func:`fk_symbolic`), standard
  or modified DH, revolute or prismatic, numeric or symbolic parameters;
* :mod:`labkit.symbolic.derivation` -- eqs. (4)-(26) step by step (:func:`derivation`);
* :mod:`labkit.symbolic.printed` -- the paper as printed, typos included (:data:`PRINTED`);
* :mod:`labkit.symbolic.expressions` -- parsing, evaluation, the zero test and the edit search;
* :mod:`labkit.symbolic.check` -- the verdicts: each printed item against the derivation
  (:func:`check_paper`);
* :mod:`labkit.symbolic.codegen` -- lambdified FK/IK, tested equal to :mod:`labkit.kinematics`;
* :mod:`labkit.symbolic.report` -- the table, JSON and the errata page of ``labkit paper-check``.

Examples
--------
Every function takes its arm first (the paper's derivation only the paper's family):

>>> from labkit import symbolic
>>> from labkit.kinematics import SEED_ARM
>>> symbolic.fk_expressions(SEED_ARM)["r13"]
c1*(c23*c4*s5 + c5*s23) + s1*s4*s5
>>> sorted({v.eq for v in symbolic.check_paper() if v.status == "erratum"}, key=int)
['6', '11', '15', '16', '22']
"""

from labkit.symbolic.check import Verdict, check_paper, summary
from labkit.symbolic.derivation import Step, derivation, fk_expressions, ik_expressions
from labkit.symbolic.printed import PRINTED, Printed
from labkit.symbolic.serial import (
    fk_symbolic,
    joint_symbols,
    link_matrices_symbolic,
    parameter_symbols,
)

__all__ = [
    "Step",
    "derivation",
    "fk_expressions",
    "ik_expressions",
    "Printed",
    "PRINTED",
    "Verdict",
    "check_paper",
    "summary",
    "fk_symbolic",
    "joint_symbols",
    "parameter_symbols",
    "link_matrices_symbolic",
]
