"""Direct collocation: the dynamics collocated on a mesh, one NLP solved by IPOPT.

:mod:`.method` is the method's solve (:func:`solve_collocation`); :mod:`.transcription` builds the NLP (one
interval's constraints mapped over the mesh, cached), :mod:`.derivatives` its structured derivatives,
:mod:`.warmstart` the guess, the scales and the initial point, and :mod:`.nlp_model` which model the NLP
carries (a compliant base the mesh does not resolve is taken as rigid) and what the mesh must resolve.
"""

from .method import solve_collocation as solve_collocation
from .nlp_model import BASES as BASES
from .nlp_model import UNRESOLVED_OMEGA_H as UNRESOLVED_OMEGA_H
from .nlp_model import resolving_intervals as resolving_intervals

__all__ = ["solve_collocation", "BASES", "UNRESOLVED_OMEGA_H", "resolving_intervals"]
