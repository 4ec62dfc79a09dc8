"""The paper's derivation records outside any one system, and the systems it derives."""

from __future__ import annotations

from collections.abc import Iterator

from kalman.export.records import Derived, Entry

#: the set-up of fig:amplification: sphere, eq:noisy_flow on [0, 5 pi], z(0) = (0, 0, pi/4)
_NOISE_SETUP = "sphere E = 0, control eq:noisy_flow on [0, 5 pi], z(0) = (0, 0, pi/4)"


def derive_paper() -> Iterator[Entry]:
    """The paper's records outside any one system: the small-noise endpoint covariance.

    Leading order in ``D`` of eq. ``eq:sde`` for the set-up of
    ``fig:amplification`` (``kalman.stochastic.small_noise``): ``Cov(x_e, y_e) = D C +
    O(D^2)`` with and without the flow, ``sigma_e^2 = D tr C + O(D^2)``
    (``eq:sigma_e``) and the exact limit of ``sigma_e(flow)/sigma_e(no flow)``.
    """
    from kalman.checks.experiments.noise_setup import paper_small_noise_amplification

    amplification = paper_small_noise_amplification()
    how = "kalman.checks.experiments.noise_setup.paper_small_noise_amplification"
    assumptions = (_NOISE_SETUP, "leading order as D -> 0")
    for case, result in (
        ("flow", amplification.with_flow),
        ("no-flow", amplification.without_flow),
    ):
        words = case.replace("-", " ")
        said = (f"To leading order in $D$, {'with' if case == 'flow' else 'without'} the flow, the"
                " endpoint $(x_e, y_e)$ under rotational diffusion has the covariance"
                " $D\\,C + O(D^2)$ with $C =$",)  # fmt: skip
        yield Derived(f"paper-small-noise-covariance-{case}",
                      f"small-noise endpoint covariance of (x_e, y_e) / D, {words}",
                      result.covariance, f"{how} (covariance)", assumptions, sentence=said)  # fmt: skip
        said = (r"and the spread $\sigma_e^2 = D \operatorname{tr} C + O(D^2)$, so that"
                r" $\sigma_e^2/D \to$",)  # fmt: skip
        yield Derived(f"paper-small-noise-spread-{case}", f"sigma_e^2 / D as D -> 0, {words}",
                      result.spread_coefficient, f"{how} (spread_coefficient)", assumptions,
                      sentence=said)  # fmt: skip
    said = (r"As $D \to 0$ the flow multiplies the spread by"
            r" $\sigma_e(\text{flow})/\sigma_e(\text{no flow}) \to$",)  # fmt: skip
    yield Derived("paper-small-noise-amplification", "lim sigma_e(flow) / sigma_e(no flow) as D -> 0",
                  amplification.factor, f"{how} (factor)", assumptions, sentence=said)  # fmt: skip
