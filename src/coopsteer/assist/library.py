"""The library of assist designs: each built-in's records, and the one dispatch the step calls.

Every design is a module with ``PARAMS`` and ``STATE`` (its own records, nested under
``p.assist.<name>`` and ``s.assist.<name>``), ``params(assist_settings, speed_mps, dt_s)`` and a
compiled ``update(m, p, s)`` that sees only the measurements ``m``
(:mod:`coopsteer.assist.measured`) and returns ``(tau_das [N*m], gain, target lane,
authority)``. Choosing an assist changes which update :func:`decide_assist` runs, not the loop.
"""

from __future__ import annotations

from coopsteer._jit import jit
from coopsteer.assist import bandwidth, external, fdca, gain_tuned, game, loha_tlc, override, policy, tlc
from coopsteer.codes import Condition

#: The built-in designs by condition (``none`` has no records and no update).
DESIGNS = {
    Condition.GAIN_TUNED: gain_tuned,
    Condition.TLC: tlc,
    Condition.FDCA: fdca,
    Condition.LOHA_TLC: loha_tlc,
    Condition.BANDWIDTH: bandwidth,
    Condition.OVERRIDE: override,
    Condition.GAME: game,
    Condition.EXTERNAL: external,
    Condition.POLICY: policy,
}


@jit
def decide_assist(m, p, s):
    """The update of the condition ``p.condition``: ``(tau_das, gain, target lane, authority)``.

    ``p`` and ``s`` are ``p.assist`` and ``s.assist``; no assist (``none``) pushes nothing, has no
    gain and keeps the lane the CG is in.
    """
    c = p.condition
    if c == Condition.GAIN_TUNED:
        return gain_tuned.update(m, p.gain_tuned, s.gain_tuned)
    if c == Condition.TLC:
        return tlc.update(m, p.tlc, s.tlc)
    if c == Condition.FDCA:
        return fdca.update(m, p.fdca, s.fdca)
    if c == Condition.LOHA_TLC:
        return loha_tlc.update(m, p.loha_tlc, s.loha_tlc)
    if c == Condition.BANDWIDTH:
        return bandwidth.update(m, p.bandwidth, s.bandwidth)
    if c == Condition.OVERRIDE:
        return override.update(m, p.override, s.override)
    if c == Condition.GAME:
        return game.update(m, p.game, s.game)
    if c == Condition.EXTERNAL:
        return external.update(m, p.external, s.external)
    if c == Condition.POLICY:
        return policy.update(m, p.policy, s.policy)
    return 0.0, 0.0, m.lane, 0.0
