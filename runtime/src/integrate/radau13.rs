//! Radau IIA of order 13 (seven stages), **test-only**: the s = 7 member of Hairer's
//! variable-order `radau.f`, given to the engine (`radau_iia`) as data, to show that a
//! method is a [`Tableau`] and nothing else. It is no user-visible method (no `Method`, no
//! `by_name`): it has not been validated on the scenes, and an order-13 method would want
//! a dense output of its own order (the two-step Hermite used here is of order 9).
//!
//! The coefficients are `radau_coefficients.py 7`'s (60-digit arithmetic, printed to 21
//! digits; γ, the α, β and DD agree with `radau.f`'s COERCV for NS = 7). The tests check
//! them with the engine's tableau check (C(7), B(13) but not B(14), T⁻¹ T = I,
//! A T Λ T⁻¹ = I, the embedded formula of order 7, NIT and EXPM) and run the engine on
//! oscillators with exact solutions (order 13 at fixed steps, the error following the
//! tolerance in fewer steps than radau9).

use super::radau_iia::{DenseOutput, Extrapolation, RadauIIA, Tableau};
use super::{IntegrateError, Settings};

/// The Radau IIA (order 13, s = 7) coefficients: nodes, Butcher matrix, T with
/// T⁻¹ A⁻¹ T = blockdiag(γ, [[αₖ, −βₖ], [βₖ, αₖ]] for k = 1, 2, 3), T⁻¹, the error weights.
#[allow(clippy::excessive_precision)]
mod coefficients {
    /// Number of stages.
    pub const S: usize = 7;
    /// The nodes c₁ … c₇ (c₇ = 1).
    pub const C: [f64; S] = [
        2.93164271597848919721e-2,
        1.4807859966848429185e-1,
        3.36984690281154299097e-1,
        5.58671518771550132081e-1,
        7.69233862030054500917e-1,
        9.26945671319741114852e-1,
        1.0,
    ];
    /// The Butcher matrix A (row-major); its last row is the weights b.
    pub const A: [[f64; S]; S] = [
        [
            3.75462649939213313337e-2,
            -1.40393345564604015376e-2,
            1.03527896007423009368e-2,
            -8.1583225402750119092e-3,
            6.38841387953468494376e-3,
            -4.60232677914865549935e-3,
            1.82894256147064370404e-3,
        ],
        [
            8.01475965156189677952e-2,
            8.10620639858915366796e-2,
            -2.12379921207110349371e-2,
            1.40002912388171189837e-2,
            -1.02341857300901638292e-2,
            7.15346515136459049806e-3,
            -2.81263937240672334034e-3,
        ],
        [
            7.20638469418819021134e-2,
            1.71068354983886619424e-1,
            1.09614564040072109233e-1,
            -2.46198717289840538623e-2,
            1.47603770439508170732e-2,
            -9.57525939679140055633e-3,
            3.67267839713830567157e-3,
        ],
        [
            7.57051258198244204246e-2,
            1.54090155142171144646e-1,
            2.27107736673202386411e-1,
            1.17478187037024781988e-1,
            -2.3810827153044173582e-2,
            1.27099855336612056336e-2,
            -4.60884428128963344034e-3,
        ],
        [
            7.39123421631918465408e-2,
            1.61355607615942432186e-1,
            2.0686724155210419782e-1,
            2.37007115342694234762e-1,
            1.03086793533813446624e-1,
            -1.88541391525804488401e-2,
            5.85890097488879182398e-3,
        ],
        [
            7.47055620597962301723e-2,
            1.58307223872468700658e-1,
            2.14153423267200031109e-1,
            2.19877847031860039987e-1,
            1.98752121680635269802e-1,
            6.9265501605509133231e-2,
            -8.11600819772829010788e-3,
        ],
        [
            7.44942355560103179332e-2,
            1.59102115733650740872e-1,
            2.12351889502977804199e-1,
            2.2355491450728323475e-1,
            1.90474936822115576903e-1,
            1.19613744612656202894e-1,
            2.0408163265306122449e-2,
        ],
    ];
    /// T (row-major).
    pub const T: [[f64; S]; S] = [
        [
            -2.15375462731052642283e-3,
            2.15675513513207733869e-2,
            8.78356792514414440733e-3,
            -4.0551614523310238982e-3,
            4.42723275326828547968e-3,
            -1.23864618795287405638e-3,
            -2.76061748054385249955e-3,
        ],
        [
            1.60002507788042852683e-3,
            -3.81316481344115466944e-2,
            -2.15255605940068755238e-2,
            8.41556827655958923718e-3,
            -4.0319495702245494923e-3,
            -6.66663533939633818176e-5,
            3.18547482516620984875e-3,
        ],
        [
            -4.05910730194768309165e-3,
            5.73965089393817153976e-2,
            5.88505292084267910561e-2,
            -8.56043106160343206018e-3,
            -6.92321266502390892414e-3,
            -2.35218098294333834054e-3,
            4.16907772529756269141e-4,
        ],
        [
            -1.57504880793768442035e-2,
            -3.82146935969683504846e-2,
            -1.65736811272943851241e-1,
            -3.73712423023844574191e-2,
            8.2390072985077194045e-3,
            3.11507115234617525273e-3,
            2.51166049134388219284e-2,
        ],
        [
            -1.12977661024220807609e-1,
            -2.49174212465263686331e-1,
            2.73563305798662321213e-1,
            5.36676137918177009428e-3,
            1.93211116101262014431e-1,
            1.01717732481715146808e-1,
            9.50450203560462282104e-2,
        ],
        [
            -4.58381043183931501028e-1,
            5.31584649083628429205e-1,
            4.86322836617572894057e-1,
            5.26574226458449262914e-1,
            2.75534394989625814193e-1,
            5.21751945274765285295e-1,
            1.28071944635543894414e-1,
        ],
        [-8.81391578353818376313e-1, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0],
    ];
    /// T⁻¹ (row-major).
    pub const TI: [[f64; S]; S] = [
        [
            -2.58131926319982229276e+2,
            -1.89073763081398508952e+2,
            -4.90873148179301311944e+1,
            -4.11064746966142841811,
            -4.05344788931556330418,
            3.11275536660734607655,
            -1.64677491355844465017,
        ],
        [
            -3.00739016945129213173,
            -1.10158660787657713291e+1,
            1.48779945613165628149,
            2.13038815955928245943,
            -1.81614108681756562482,
            1.13432558789516110008,
            -4.14699045943303531993e-1,
        ],
        [
            -8.44196318832108468176,
            -6.50525274057515002817e-1,
            6.9406707303698764788,
            -3.20504752559789843157,
            1.07128094354647858978,
            -3.54850749121622187973e-1,
            9.19854913278655415441e-2,
        ],
        [
            7.46783322350226997715e+1,
            8.7408588979900816402e+1,
            4.02415873737999787701,
            -3.71480631515836418664,
            -3.43009398598231735074,
            2.69660480976531237885,
            -9.38692743607546193357e-1,
        ],
        [
            5.83565288519065772424e+1,
            -1.00687739578001809632e+1,
            -3.03663888425666712081e+1,
            -1.02002086518486598503,
            -1.12417500378424962127e-1,
            1.8906408310003776228,
            -9.71648639383148228217e-1,
        ],
        [
            -2.99186248028252096679e+2,
            -2.43040745368744791182e+2,
            -4.87771040780378692122e+1,
            -2.03867190574193440528,
            1.67356023986108494427,
            -1.08737403205710616446,
            9.01938249296099373843e-1,
        ],
        [
            -9.30765028974353059116e+1,
            2.3881631056281144277e+1,
            3.92788807308138438271e+1,
            1.43889156854910800699e+1,
            -3.51043839939936122109,
            4.86328488556618070121,
            -2.2464827295912399164,
        ],
    ];
    /// The real eigenvalue γ of A⁻¹.
    pub const GAMMA: f64 = 8.9368327884052163373;
    /// Real parts α₁ … α₃ of the complex eigenvalue pairs of A⁻¹.
    pub const ALPHA: [f64; 3] = [
        4.37869356150680600252,
        7.14105521918764010577,
        8.51183482510294572305,
    ];
    /// Imaginary parts β₁ > β₂ > β₃ > 0 of the complex eigenvalue pairs of A⁻¹.
    pub const BETA: [f64; 3] = [
        1.01696932837950116273e+1,
        6.62304592263927597062,
        3.28101362432505883004,
    ];
    /// Error-estimate weights dᵢ = γ eᵢ (Hairer's DD).
    pub const DD: [f64; S] = [
        -5.43744368941286145146e+1,
        7.00002400425918651204,
        -2.35566109198755719226,
        1.13228906610613438638,
        -6.46891326767358711867e-1,
        3.87533385375352377425e-1,
        -1.42857142857142857143e-1,
    ];
}

use coefficients::{ALPHA, BETA, C, DD, GAMMA, S, T, TI};

/// Radau13 as data: `radau.f`'s NIT = 7 + ⌊2.5 (s − 3)⌋ = 17 and tolerance exponent
/// (s + 1)/(2s) = 4/7, its divided-difference starting values, radau9's dense output and
/// landing on a spin-up ramp's end.
fn tableau() -> Tableau<S, 3> {
    const EXPM: f64 = 8.0 / 14.0;
    Tableau {
        name: "radau13",
        c: C,
        t: T,
        ti: TI,
        gamma: GAMMA,
        pairs: std::array::from_fn(|k| (ALPHA[k], BETA[k])),
        dd: DD,
        nit: 17,
        expm: EXPM,
        newton_power: |rtol| rtol.powf(1.0 / EXPM - 1.0),
        extrapolation: Extrapolation::DividedDifferences,
        dense: DenseOutput::TwoStepHermite,
        lands_on_ramp_end: true,
    }
}

/// Radau13, adaptive (see [`RadauIIA::adaptive`]).
fn adaptive(settings: &Settings) -> Result<RadauIIA<S, 3>, IntegrateError> {
    RadauIIA::adaptive(tableau(), settings)
}

/// Radau13 with a fixed step (see [`RadauIIA::fixed`]).
fn fixed(settings: &Settings) -> Result<RadauIIA<S, 3>, IntegrateError> {
    RadauIIA::fixed(tableau(), settings)
}

mod tests {
    use super::coefficients::A;
    use crate::integrate::radau_iia::tests::assert_radau_iia;
    use crate::integrate::{Integrator, Outcome, OutputSpec, Settings};
    use crate::problems::{ExactSolution, HarmonicOscillator, TwoDof, max_error, orders, run};

    #[test]
    fn tableau_is_the_radau_iia_method_of_order_13() {
        assert_radau_iia(&super::tableau(), &A, 1e-14);
    }

    /// Max error at the steps of `integrator` on `model` to `t_end`, and the steps taken.
    fn error<E: ExactSolution>(
        model: &E,
        mut integrator: impl Integrator,
        t_end: f64,
    ) -> (f64, usize) {
        let (report, samples) = run(model, &mut integrator, t_end, OutputSpec::Steps);
        assert_eq!(report.outcome, Outcome::Completed);
        (max_error(model, &samples), integrator.stats().steps)
    }

    #[test]
    fn radau13_is_thirteenth_order() {
        // Fixed steps, Newton to rounding level, errors above the rounding floor (~1e-13
        // here, reached at h = 1): each halving gains 2^13 ≈ 8192 (an order-9 method 512).
        let make = |h| {
            let settings = Settings {
                step: h,
                rtol: 1e-14,
                atol: 1e-14,
                ..Settings::default()
            };
            super::fixed(&settings).unwrap()
        };
        let ho = HarmonicOscillator::new(1.0);
        for steps in [[4.0, 2.0], [5.0, 2.5]] {
            let e = steps.map(|h| error(&ho, make(h), 20.0).0);
            let p = orders(&e)[0];
            eprintln!("radau13 oscillator, h = {steps:?}: errors {e:?} order {p:.3}");
            assert!(
                (p - 13.0).abs() < 1.0,
                "h = {steps:?}: order {p}, expected 13"
            );
        }
    }

    #[test]
    fn adaptive_radau13_follows_the_tolerance_in_fewer_steps_than_radau9() {
        let model = TwoDof::new();
        for k in [6, 8, 10] {
            let tol = 10f64.powi(-k);
            let settings = Settings {
                rtol: tol,
                atol: tol,
                ..Settings::default()
            };
            let (e13, steps13) = error(&model, super::adaptive(&settings).unwrap(), 20.0);
            let radau9 = crate::integrate::Radau9::adaptive(&settings).unwrap();
            let (e9, steps9) = error(&model, radau9, 20.0);
            eprintln!(
                "tol {tol:e}: radau13 {e13:.2e} in {steps13} steps, radau9 {e9:.2e} in {steps9}"
            );
            assert!(e13 < 100.0 * tol, "tol {tol:e}: error {e13:e}");
            assert!(
                steps13 < steps9,
                "tol {tol:e}: {steps13} steps vs radau9's {steps9}"
            );
        }
    }
}
