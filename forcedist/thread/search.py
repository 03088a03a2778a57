"""The seed's contact search: lower, rotate about the first contact, rotate about two.

(docs/design.md §33; Wiedmann & Sturges 2006.)  Poses map bolt-frame points to the nut
(world) frame, ``x = R x_b + t``.

1. *Lower* the bolt along ``-z`` until the meshes touch (coal's conservative advancement,
   closed by bisection to ``TOUCH`` [m]).
2. *Rotate about the first contact* ``p1`` about the axis of the load's moment about ``p1``
   until a second contact appears.
3. *Rotate about the two-contact axis* ``p1 p2``, in the sense the load turns the bolt,
   until a third contact appears or the centre of mass stops descending (its height on
   the rotation circle has a closed-form minimum).

By default (``pivot="roll"``) the pivots roll on the exact surfaces, merge when their
valleys do, a new contact is a distinct local minimum of the exact gap, and a valley flat
along the helix is a line held at its ends (:meth:`Searcher.roll_until_contact`).
``pivot="fixed"`` is the seed's tessellated procedure: a new contact lies beyond
``EXCLUDE · P`` of fixed pivots (:meth:`Searcher.min_gap`; ``driver="mesh"`` lets coal's
distance advance first).  Contacts are refined on the exact surfaces (:func:`~.refine.refine`).
"""

from __future__ import annotations

from .fixed import FixedPivots
from .rolling import Rolling


class Searcher(FixedPivots, Rolling):
    """The meshes and queries of one thread pair, and the contact search's rotations.

    The queries are :class:`~.queries.ThreadQueries`'s, the fixed-pivot rotations
    :class:`~.fixed.FixedPivots`'s and the rolling ones :class:`~.rolling.Rolling`'s.

    Parameters
    ----------
    geo
        The pair.
    deflection_deg
        Angular deflection of both meshes [deg].
    driver
        With ``pivot="fixed"``: ``"mesh"`` (default): coal's mesh distance drives the
        rotations of steps 2 and 3 until the meshes are within :attr:`chord` of a new
        contact, and the exact solids finish; ``"exact"``: the vertex test against the
        exact solids drives them throughout.  Both give the same contact angles, poses and
        contacts.  With ``pivot="roll"`` the rotations are always driven by the exact
        vertex test (:meth:`roll_until_contact`; coal drives only the lowering), so
        ``driver`` has no effect there (docs/design.md §33).
    pivot
        ``"roll"`` (default): the pivots roll on the exact surfaces
        (:meth:`roll_until_contact`), pivots whose valleys merge are one contact
        (:meth:`merged`), and a new contact is a distinct local minimum of the exact gap; a
        start it cannot close within ``DEPTH_TOL · P`` is refused.  ``"fixed"``: the seed's
        tessellated-penetration procedure, the rotations turn about fixed pivots and a new
        contact lies beyond ``EXCLUDE · P`` (the pivots' neighbourhoods may penetrate, by
        up to tens of µm) (docs/design.md §33).
    """
