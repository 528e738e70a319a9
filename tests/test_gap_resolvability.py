"""What the records resolve before any fit (compare.gap.resolvability) and the verdict it guards: the smallest
resolvable change is where the model's own misfit reaches the diagnosis's bound; an effect the specimens' free
moduli absorb is not resolvable; an effect below its resolvable change is never named as another effect."""

import numpy as np
import pytest

from compare.gap import effects as fx
from compare.gap.cases import Candidate
from compare.gap.diagnose import analyse
from compare.gap.fit import NUISANCE_SPAN, fit
from compare.gap.rank import THRESHOLD
from compare.gap.resolvability import _values, is_resolvable, reference_cases, resolvability
from compare.gap.validate import twin_makers


def _case(kind, i=1, u=None):
    maker = twin_makers.TwinMaker(None)
    u = twin_makers.points([kind], i + 1, 0)[kind][i] if u is None else u
    base, clean, truth = maker.make(kind, i, u)
    return twin_makers.twin_case(base, clean, twin_makers.noise_rng(0, kind, i), f"{kind}-{i}"), truth


@pytest.mark.parametrize("effect", [fx.COMPLIANCE, fx.FRICTION])
def test_smallest_change_is_where_the_misfit_reaches_the_bound(effect):
    case, _ = _case("none")
    base = fit([case], Candidate(()))
    r = resolvability([case], [effect], base, THRESHOLD)[effect.name]
    assert r["no_change"] == 0.0 and r["up"] is not None
    ref = reference_cases([case], base)
    m = lambda v: fit(ref, Candidate((effect,)), theta=_values(effect, v)).chi2
    p = effect.param(effect.primary)
    u_up = p.to_unit(r["up"])
    assert m(r["up"]) >= r["bound_misfit"]
    assert m(p.from_unit(u_up - 0.1 / 2 ** 5)) < r["bound_misfit"]  # one bisection step inside: below the bound
    assert r["bound_misfit"] == pytest.approx(THRESHOLD + np.log(len(case.use)))
    assert is_resolvable(r, 2 * r["up"]) and not is_resolvable(r, 0.5 * r["up"])


def test_compliance_absorbed_by_free_moduli_is_not_resolvable():
    """Crosshead records of one shape, each modulus free: 1/k = h/(E A) + C, C is any E's (docs: identifiability)."""
    cases, _, _ = twin_makers.series_cases("series_compliance", 0, np.array([0.5, 0.5]),
                                           twin_makers.noise_rng(0, "series_compliance", 0))
    crosshead = [c for c in cases if c.free_E]
    base = fit(crosshead, Candidate(()))
    r = resolvability(crosshead, [fx.COMPLIANCE], base, THRESHOLD)["compliance"]
    # every C is a stiffer specimen until the specimen's modulus reaches the top of its fitting range
    # (NUISANCE_SPAN x its guess): C_max = H / A (1 / E_app - 1 / (20 E_app)), E_app the crosshead modulus
    c_max = min(c.lab.meta["height_m"] / c.lab.meta["area_m2"] * (1 - 1 / NUISANCE_SPAN) / c.E_guess
                for c in crosshead)
    assert r["up"] >= 0.9 * c_max
    with_ext = resolvability(cases, [fx.COMPLIANCE], fit(cases, Candidate(())), THRESHOLD)["compliance"]
    assert with_ext["up"] < 0.05 * c_max  # the specimen with extensometers separates them


def test_friction_below_its_resolvable_change_is_not_named_as_another_effect():
    case, _ = _case("friction", 1, np.array([0.0, 0.5]))  # mu = 0.05, the bottom of the twins' range
    maker = twin_makers.TwinMaker(None)
    base, _, _ = maker.make("friction", 1, np.array([0.0, 0.5]))
    result = analyse([case], None, None, lambda _: None, held=False, uncertainty=False)
    r = result["resolvability"]["friction"]
    mu_small = 0.3 * r["up"]  # a third of the smallest resolvable change
    small = {"friction": {"platen_mu": mu_small}}
    twin = base.curve([(fx.FRICTION, small["friction"])], exact=True)
    weak = twin_makers.twin_case(base, twin, np.random.default_rng(5), "weak")
    got = analyse([weak], None, None, lambda _: None, held=False, uncertainty=False)
    assert got["verdict"]["effect"] in (None, "friction")
    assert got["verdict"]["status"] in ("none", "not_resolvable")
    assert "smallest changes these records resolve" in got["verdict"]["text"]
