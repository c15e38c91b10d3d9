use super::*;
use crate::analytic::{AnalyticScene, Parallelogram};
use crate::camera::Camera;
use crate::checked::CheckedScene;
use crate::material::Material;

const WIDTH: u32 = 12;
const HEIGHT: u32 = 9;

/// A coloured diffuse floor and a glossy back wall (diffuse + Beckmann
/// n = 30, so lobe selection and glossy sampling are exercised) lit by a
/// small rectangular light facing down, seen from below its height: the
/// light's bright face in the upper part of the image, the lit floor with
/// fall-off below, the wall with a highlight, black sky at the sides
/// (paths that escape).
static ROOM: [Parallelogram; 3] = [
    Parallelogram::new(
        Vec3::new(-2.0, -1.0, -4.0),
        Vec3::new(0.0, 0.0, 5.0),
        Vec3::new(4.0, 0.0, 0.0),
        Material::diffuse(Vec3::new(0.7, 0.5, 0.3)),
    ),
    Parallelogram::new(
        Vec3::new(-2.0, -1.0, -4.0),
        Vec3::new(4.0, 0.0, 0.0),
        Vec3::new(0.0, 3.0, 0.0),
        Material::glossy(Vec3::new(0.2, 0.4, 0.3), Vec3::splat(0.4), 30.0),
    ),
    // Facing down: (1.2, 0, 0) × (0, 0, 1) = (0, −1.2, 0).
    Parallelogram::new(
        Vec3::new(-0.6, 0.6, -2.5),
        Vec3::new(1.2, 0.0, 0.0),
        Vec3::new(0.0, 0.0, 1.0),
        Material::emitter(Vec3::new(6.0, 5.0, 4.0)),
    ),
];

/// [`ROOM`], every answer checked.
fn room() -> CheckedScene<AnalyticScene<'static>> {
    seen(&ROOM)
}

/// `quads` seen as [`room`] is, every answer checked.
fn seen(quads: &[Parallelogram]) -> CheckedScene<AnalyticScene<'_>> {
    let camera = Camera::look_at(
        Vec3::new(0.0, 0.0, 2.0),
        Vec3::new(0.0, -0.3, -2.0),
        Vec3::Y,
        50.0,
        WIDTH,
        HEIGHT,
    )
    .unwrap();
    CheckedScene::new(AnalyticScene::new(&[], quads, camera))
}

// ----- the small step -----

/// The step keeps coordinates in [0, 1) (also from the extreme fixed-point
/// values 0 and 2³² − 1), its magnitude is log-uniform on [s₁, s₂] and
/// its sign is independent of the magnitude with probability ½.
///
/// N = 200 000 displacements u' − u (mod 1, read as signed: |δ| ≤ 1/64 <
/// ½ so this is the exact displacement) in K = 16 bins of ln|δ| that are
/// equiprobable under the log-uniform law.
/// * Symmetry: given a bin's count n_b, n_b⁺ ~ Binomial(n_b, ½), so
///   Σ_b (n_b⁺ − n_b⁻)² / n_b is χ²_K (n_b ≈ 12 500, the normal
///   approximation is excellent): mean K = 16, sd √(2K) ≈ 5.7; bound at
///   mean + 6 sd (P ≈ 10⁻⁵).
/// * Magnitude: Σ_b (n_b − N/K)² / (N/K) is χ²_{K−1}; same bound with
///   K − 1.
#[test]
fn small_step_stays_in_unit_interval_and_is_symmetric() {
    let step = SmallStep::default();
    assert!(step.is_valid());
    let kernel = step.kernel();
    let (s1, s2) = (step.min as f64, step.max as f64);
    let mut rng = PcgSampler::new(3, 7);
    const K: usize = 16;
    let n = 200_000usize;
    let (mut pos, mut neg) = ([0u64; K], [0u64; K]);
    for i in 0..n {
        let u = match i % 50 {
            0 => 0,
            1 => u32::MAX,
            2 => 1 << 31,
            _ => rng.next_u32(),
        };
        let v = kernel.apply(u, rng.next_u32());
        let f = u32_to_unit_f32(v);
        assert!((0.0..1.0).contains(&f), "{u} -> {v} = {f}");
        let delta = v.wrapping_sub(u) as i32;
        let m = delta.unsigned_abs() as f64 / FIXED_ONE as f64;
        assert!(
            m >= s1 * (1.0 - 1e-6) && m <= s2 * (1.0 + 1e-6),
            "|δ| = {m}"
        );
        let bin = ((K as f64 * (s2 / m).ln() / (s2 / s1).ln()) as usize).min(K - 1);
        if delta > 0 {
            pos[bin] += 1
        } else {
            neg[bin] += 1
        }
    }
    let bound = |dof: f64| dof + 6.0 * (2.0 * dof).sqrt();
    let chi_sign: f64 = (0..K)
        .map(|b| (pos[b] as f64 - neg[b] as f64).powi(2) / (pos[b] + neg[b]) as f64)
        .sum();
    assert!(
        chi_sign < bound(K as f64),
        "sign χ² = {chi_sign}: {pos:?} {neg:?}"
    );
    let expected = n as f64 / K as f64;
    let chi_mag: f64 = (0..K)
        .map(|b| ((pos[b] + neg[b]) as f64 - expected).powi(2) / expected)
        .sum();
    assert!(
        chi_mag < bound((K - 1) as f64),
        "magnitude χ² = {chi_mag}: {pos:?} {neg:?}"
    );
}

/// Invalid step sizes do not panic and keep values in [0, 1).
#[test]
fn degenerate_step_sizes_are_harmless() {
    let mut rng = PcgSampler::new(4, 0);
    for (min, max) in [
        (0.0, 0.0),
        (f32::NAN, 0.1),
        (0.1, f32::INFINITY),
        (0.5, 0.1),
        (-1.0, 2.0),
        (1e-30, 1e30),
    ] {
        let step = SmallStep { min, max };
        assert!(!step.is_valid());
        let k = step.kernel();
        for _ in 0..100 {
            let v = k.apply(rng.next_u32(), rng.next_u32());
            assert!(u32_to_unit_f32(v) < 1.0);
        }
    }
}

// ----- lazy mutation -----

/// Lazy mutation is the eager chain, bit for bit. One coordinate, so the
/// two samplers can be made to consume the same mutation randomness: the
/// eager one reads coordinate 0 in every proposal except rejected large
/// steps (whose fresh draw is discarded and leaves the state as it is, so
/// the eager one stays up to date after every accepted proposal), the
/// lazy one only in some, and in every rejected small step (whose
/// discarded draw the eager one would otherwise have consumed alone,
/// between the draws the lazy one replays). Before the lazy sampler
/// reads, its stream is set to the eager one's as it was at the first
/// proposal whose draw the lazy read replays: the proposal itself for a
/// large step, else the last accepted large step (the fresh uniform) or
/// the one after the lazy sampler's previous read, whichever is later.
/// The eager sampler is itself checked against an explicit model
/// (proposal = step(current, draw), or a fresh draw for a large step;
/// current changes only on accept), so a rejected proposal must leave
/// the old value exactly.
#[test]
fn lazy_mutation_equals_eager() {
    let mut eager = PrimarySamples::<4>::new(9, 2);
    let mut lazy = eager.clone();
    let mut plan = PcgSampler::new(10, 0);
    let step = SmallStep::default();
    let kernel = step.kernel();
    let mut snapshots: Vec<PcgSampler> = Vec::new();
    let mut model: Option<u32> = None;
    let (mut last_lazy_read, mut last_large) = (None::<usize>, 0usize);
    let (mut lazy_reads, mut long_catch_ups, mut stale_reads) = (0, 0, 0);
    for p in 0..5000usize {
        let large = plan.next_f32() < 0.2;
        let accept = plan.next_f32() < 0.7;
        let eager_reads = accept || !large;
        let lazy_reads_now = eager_reads && (!accept || plan.next_f32() < 0.1);
        snapshots.push(eager.rng.clone());

        eager.start_iteration(large, step);
        lazy.start_iteration(large, step);
        if eager_reads {
            let f = eager.next_f32();
            let e = eager.proposed[0];
            assert_eq!(f, u32_to_unit_f32(e));
            let mut m = snapshots[p].clone();
            let expected = if large {
                m.next_u32()
            } else {
                let cur = *model.get_or_insert_with(|| m.next_u32());
                kernel.apply(cur, m.next_u32())
            };
            assert_eq!(e, expected, "proposal {p}: eager differs from the model");
            if accept {
                model = Some(e);
            }
            if lazy_reads_now {
                let from = if large {
                    p
                } else {
                    last_lazy_read.map_or(0, |r| r + 1).max(last_large)
                };
                if p - from > 3 {
                    long_catch_ups += 1;
                }
                if !large && lazy.modified[0] < lazy.last_large_step {
                    stale_reads += 1;
                }
                lazy.rng = snapshots[from].clone();
                lazy.next_f32();
                assert_eq!(
                    lazy.proposed[0], e,
                    "proposal {p}: lazy differs from eager (replay from {from})"
                );
                last_lazy_read = Some(p);
                lazy_reads += 1;
            }
        }
        if accept {
            eager.accept();
            lazy.accept();
            if large {
                last_large = p;
            }
        } else {
            eager.reject();
            lazy.reject();
        }
        assert_eq!(eager.iteration(), lazy.iteration());
    }
    // The schedule exercised what it is meant to.
    assert!(
        lazy_reads > 1000 && long_catch_ups > 100 && stale_reads > 100,
        "{lazy_reads} {long_catch_ups} {stale_reads}"
    );
}

/// With every coordinate brought up to date first, a rejected proposal
/// (large or small, reading fewer or more than D numbers) leaves the
/// stored state bit for bit as it was; an accepted one changes exactly
/// the coordinates it read, and a large step marks the others stale.
#[test]
fn rejected_proposal_leaves_the_state_unchanged() {
    const D: usize = 16;
    let mut s = PrimarySamples::<D>::new(5, 5);
    let mut plan = PcgSampler::new(6, 0);
    let step = SmallStep::default();
    for _ in 0..3000 {
        for i in 0..D {
            s.catch_up(i);
        }
        let before = s.clone();
        let large = plan.next_f32() < 0.3;
        let reads = (plan.next_u32() % (D as u32 + 8)) as usize;
        s.start_iteration(large, step);
        for i in 0..reads {
            let v = s.next_f32();
            assert!((0.0..1.0).contains(&v));
            if i < D {
                assert_eq!(v, u32_to_unit_f32(s.proposed[i]));
            }
        }
        assert_eq!(s.coordinates_read(), reads);
        if plan.next_f32() < 0.5 {
            s.reject();
            assert_eq!(s.values, before.values);
            assert_eq!(s.modified, before.modified);
            assert_eq!(
                (s.iteration, s.last_large_step),
                (before.iteration, before.last_large_step)
            );
        } else {
            s.accept();
            assert_eq!(s.iteration, before.iteration + 1);
            for i in 0..D {
                if i < reads {
                    assert_eq!((s.values[i], s.modified[i]), (s.proposed[i], s.iteration));
                } else {
                    assert_eq!(
                        (s.values[i], s.modified[i]),
                        (before.values[i], before.modified[i])
                    );
                    assert_eq!(s.modified[i] < s.last_large_step, large);
                }
            }
        }
    }
}

// ----- dimension -----

/// A sampler that counts its reads and always returns 0.5.
struct Counting(usize);

impl Sampler for Counting {
    fn next_f32(&mut self) -> f32 {
        self.0 += 1;
        0.5
    }
}

/// The longest path the tracer can make reads exactly
/// `primary_dimension − 2` numbers (the film's two are the chain's):
/// between two large parallel white-ish planes, without emitters (so
/// nothing ends the path but the segment limit; light sampling still
/// draws its 3 numbers), every draw 0.5 bounces at 45° and survives
/// roulette (0.5 < survival 0.9).
#[test]
fn default_dimension_covers_the_path_tracer() {
    assert_eq!(primary_dimension(&PathTracer::default()), DEFAULT_DIMENSION);
    let white = Material::diffuse(Vec3::splat(0.9));
    let big = 1e5;
    let planes = [
        Parallelogram::new(
            Vec3::new(-big, -1.0, -big),
            Vec3::new(0.0, 0.0, 2.0 * big),
            Vec3::new(2.0 * big, 0.0, 0.0),
            white,
        ),
        Parallelogram::new(
            Vec3::new(-big, 1.0, -big),
            Vec3::new(2.0 * big, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 2.0 * big),
            white,
        ),
    ];
    let camera =
        Camera::look_at(Vec3::ZERO, Vec3::new(0.0, -1.0, -1.0), Vec3::Y, 40.0, 4, 4).unwrap();
    let scene = CheckedScene::new(AnalyticScene::new(&[], &planes, camera));
    for (max_segments, roulette_after) in [(16, 3), (5, 0), (5, 1), (5, 9), (1, 3), (2, 3), (0, 3)]
    {
        let tracer = PathTracer {
            max_segments,
            roulette_after,
            relaxation: crate::material::Relaxation::NONE,
        };
        let mut c = Counting(0);
        tracer.sample_film(&scene, Vec2::new(2.0, 2.0), &mut c);
        assert_eq!(c.0 + 2, primary_dimension(&tracer), "{tracer:?}");
    }
    scene.assert_clean();
}

#[test]
fn chain_size() {
    assert_eq!(core::mem::size_of::<PssmltChain>(), 1888);
    assert_eq!(core::mem::size_of::<PssmltChain<DEFAULT_DIMENSION>>(), 1888);
}

// ----- the chain -----

/// Sums splats per block of `BW × BH` pixels.
struct BlockFilm {
    blocks: Vec<Vec3>,
    splats: u64,
}

const BW: u32 = 2;
const BH: u32 = 3;
const BLOCKS_X: u32 = WIDTH / BW;
const BLOCKS: usize = (BLOCKS_X * (HEIGHT / BH)) as usize;

fn block_of(film: Vec2) -> usize {
    let x = (film.x as u32).min(WIDTH - 1) / BW;
    let y = (film.y as u32).min(HEIGHT - 1) / BH;
    (y * BLOCKS_X + x) as usize
}

impl Splat for BlockFilm {
    fn splat(&mut self, film: Vec2, value: Vec3) {
        assert!(
            film.x >= 0.0 && film.x < WIDTH as f32 && film.y >= 0.0 && film.y < HEIGHT as f32,
            "{film}"
        );
        assert!(is_finite3(value));
        self.blocks[block_of(film)] += value;
        self.splats += 1;
    }

    fn splat_independent(&mut self, film: Vec2, _value: Vec3) {
        panic!("the chain-only estimator splatted an independent sample at {film}");
    }
}

/// The chain's normalized image agrees with path tracing block by block,
/// and its b with the path tracer's mean luminance.
///
/// Chain: 24 independent seeds (streams), each bootstrapped from 2000
/// candidates and run for 80 000 steps, resolved with its own b:
/// block mean = N_pixels · b / M · (Σ splats in the block) / n_block. The
/// estimate is the mean over seeds, its standard error the seeds' sample
/// standard deviation / √24 (this captures the chain's autocorrelation,
/// which a per-step variance would not, and the error of each seed's b,
/// which moves all blocks of a seed together and dominates here).
/// Path tracer: 10⁶ samples uniform over the film; block mean =
/// N_pixels / n_block · (1/N) Σ c_i 1_block(i), standard error from the
/// per-sample variance.
/// Bound: |difference| < 4 √(se_pt² + se_chain²) per 2×3-pixel block and
/// channel (54 comparisons, strongly correlated through b). With
/// se_chain estimated from 23 degrees of freedom the statistic is about
/// Student-t₂₃, P(|t| > 4) ≈ 6·10⁻⁴ each. Blocks that see only the sky
/// must be exactly 0 in both.
/// b: merged over seeds (bootstrap and large steps, all independent
/// uniform vectors), compared to the tracer's mean luminance within
/// 4 √(se_b² + se_pt²) (both from ≥ 10⁶ independent terms: normal).
///
/// Checked to fail when the (1 − a) splat is dropped, the splat is not
/// divided by f*, small steps also feed b, the acceptance uses √f*, the
/// small step always moves up, or a rejected proposal is kept.
#[test]
fn chain_matches_path_tracing() {
    let scene = room();
    let tracer = PathTracer::default();
    let config = PssmltConfig::default();
    let n_pixels = (WIDTH * HEIGHT) as f64;
    let n_block = (BW * BH) as f64;

    // Path-traced reference.
    let samples = 1_000_000u32;
    let mut rng = PcgSampler::new(100, 0);
    let mut sum = std::vec![[0.0f64; 3]; BLOCKS];
    let mut sum2 = std::vec![[0.0f64; 3]; BLOCKS];
    let (mut lum, mut lum2) = (0.0f64, 0.0f64);
    for _ in 0..samples {
        let film = Vec2::new(
            raster(rng.next_f32(), WIDTH),
            raster(rng.next_f32(), HEIGHT),
        );
        let c = tracer.sample_film(&scene, film, &mut rng).value;
        let k = block_of(film);
        for ch in 0..3 {
            let z = c[ch] as f64 * n_pixels / n_block;
            sum[k][ch] += z;
            sum2[k][ch] += z * z;
        }
        let l = luminance(c) as f64;
        lum += l;
        lum2 += l * l;
    }
    let n = samples as f64;
    let pt_mean = |k: usize, ch: usize| sum[k][ch] / n;
    let pt_se =
        |k: usize, ch: usize| ((sum2[k][ch] / n - pt_mean(k, ch).powi(2)) / (n - 1.0)).sqrt();
    let lum_mean = lum / n;
    let lum_se = ((lum2 / n - lum_mean * lum_mean) / (n - 1.0)).sqrt();

    // Chains.
    let seeds = 24u64;
    let steps = 80_000u32;
    let mut estimates: Vec<Vec<Vec3>> = Vec::new();
    let mut b_all = NormalizationEstimate::default();
    let (mut small, mut large) = (ProposalStats::default(), ProposalStats::default());
    for s in 0..seeds {
        let mut chain = PssmltChain::<DEFAULT_DIMENSION>::bootstrap(
            &scene,
            &PssmltConfig { tracer, ..config },
            42,
            s,
            2000,
        )
        .unwrap();
        let mut film = BlockFilm {
            blocks: std::vec![Vec3::ZERO; BLOCKS],
            splats: 0,
        };
        for _ in 0..steps {
            chain.mutate(&scene, &mut film);
            assert!(chain.target() > 0.0 && chain.target().is_finite());
        }
        let scale = (n_pixels * chain.normalization().mean() / steps as f64 / n_block) as f32;
        estimates.push(film.blocks.iter().map(|v| *v * scale).collect());
        b_all.merge(chain.normalization());
        small.merge(&chain.stats().small);
        large.merge(&chain.stats().large);
        assert_eq!(chain.stats().dropped_non_finite, 0);
    }
    assert_eq!(small.proposed + large.proposed, seeds * steps as u64);
    let large_fraction = large.proposed as f64 / (seeds * steps as u64) as f64;
    assert!((large_fraction - 0.3).abs() < 0.01, "{large_fraction}");
    // Small steps should be accepted far more often than large ones here.
    assert!(
        small.acceptance_rate() > large.acceptance_rate(),
        "{small:?} {large:?}"
    );

    let m = seeds as f64;
    let (mut worst, mut dark_blocks) = (0.0f64, 0u32);
    for k in 0..BLOCKS {
        for ch in 0..3 {
            let mean = estimates.iter().map(|e| e[k][ch] as f64).sum::<f64>() / m;
            let var = estimates
                .iter()
                .map(|e| (e[k][ch] as f64 - mean).powi(2))
                .sum::<f64>()
                / (m - 1.0);
            let se = (var / m + pt_se(k, ch).powi(2)).sqrt();
            // Blocks that only see the sky are exactly 0 in both.
            let diff = mean - pt_mean(k, ch);
            let z = if se > 0.0 {
                diff / se
            } else if diff == 0.0 {
                0.0
            } else {
                f64::INFINITY
            };
            dark_blocks += (se == 0.0 && mean == 0.0) as u32;
            worst = worst.max(z.abs());
            assert!(
                z.abs() < 4.0,
                "block {k} channel {ch}: chain {mean} vs path tracing {} (se {se}, z {z})",
                pt_mean(k, ch)
            );
        }
    }
    let b_se = (b_all.standard_error().powi(2) + lum_se * lum_se).sqrt();
    let zb = (b_all.mean() - lum_mean) / b_se;
    assert!(
        zb.abs() < 4.0,
        "b = {} vs mean luminance {lum_mean} (se {b_se}, z {zb})",
        b_all.mean()
    );
    assert!(dark_blocks < 3 * BLOCKS as u32 / 4, "{dark_blocks} dark");
    std::println!(
        "worst block z {worst:.2} ({dark_blocks} dark), b z {zb:.2}, small {small:?}, large {large:?}"
    );
    scene.assert_clean();
}

/// Same seed and stream, same chain; another stream, another chain; no
/// light, a clear error.
#[test]
fn bootstrap_is_deterministic_and_reports_darkness() {
    let scene = room();
    let tracer = PathTracer::default();
    let config = PssmltConfig::default();
    let run = |stream: u64| {
        let mut chain = PssmltChain::<DEFAULT_DIMENSION>::bootstrap(
            &scene,
            &PssmltConfig { tracer, ..config },
            7,
            stream,
            300,
        )
        .unwrap();
        let mut film = BlockFilm {
            blocks: std::vec![Vec3::ZERO; BLOCKS],
            splats: 0,
        };
        for _ in 0..2000 {
            chain.mutate(&scene, &mut film);
        }
        (
            chain.film(),
            chain.contribution(),
            chain.stats().small,
            chain.stats().large,
            *chain.normalization(),
            film.blocks,
        )
    };
    let a = run(3);
    assert_eq!(a, run(3));
    assert_ne!(a, run(4));

    let err = PssmltChain::<DEFAULT_DIMENSION>::bootstrap(
        &scene,
        &PssmltConfig { tracer, ..config },
        7,
        0,
        0,
    )
    .unwrap_err();
    assert_eq!(err, Error::NoCandidates);
    // The light turned to face the sky and the wall cut below it:
    // nothing it lights is seen, and the camera sees its black back.
    let mut quads = ROOM;
    let light = &mut quads[2];
    core::mem::swap(&mut light.edge1, &mut light.edge2);
    quads[1].edge2 = Vec3::new(0.0, 1.5, 0.0);
    let dark = seen(&quads);
    let err = PssmltChain::<DEFAULT_DIMENSION>::bootstrap(
        &dark,
        &PssmltConfig { tracer, ..config },
        7,
        0,
        500,
    )
    .unwrap_err();
    assert_eq!(err, Error::NoLightCarryingPath { candidates: 500 });
    assert!(std::format!("{err}").contains("500"));
    scene.assert_clean();
    dark.assert_clean();
}

/// Proposals that carry no light are rejected and counted, never become
/// the state; the stored-dimension-overflow path (a tracer reading more
/// than D numbers) runs.
#[test]
fn zero_proposals_are_rejected_and_small_d_works() {
    let scene = room();
    let tracer = PathTracer::default();
    let config = PssmltConfig::default();
    let mut chain =
        PssmltChain::<8>::bootstrap(&scene, &PssmltConfig { tracer, ..config }, 1, 1, 200).unwrap();
    let mut film = BlockFilm {
        blocks: std::vec![Vec3::ZERO; BLOCKS],
        splats: 0,
    };
    for _ in 0..5000 {
        let out = chain.mutate(&scene, &mut film);
        assert!((0.0..=1.0).contains(&out.acceptance));
        assert!(chain.target() > 0.0 && chain.target().is_finite());
    }
    let stats = chain.stats();
    assert!(stats.small.rejected_zero > 0 && stats.large.rejected_zero > 0);
    assert!(stats.small.accepted + stats.small.rejected_zero <= stats.small.proposed);
    scene.assert_clean();
}

/// A state whose f* is subnormal (a dim path: the tracer's f/p can be
/// anywhere in f32's range) splats finite, non-negative values
/// (`sampler` fuzz finding crash-61279ae8: (1 − a)/f* overflowed and the
/// splat became [∞, NaN, NaN]). Their luminance is (1 − a) only up to
/// the subnormal rounding of f* (6% at f* = 2⁻¹⁴⁹): the splat is
/// c = f / f* with the very f* the chain targets, which is what keeps
/// E[c] = ∫ f / b exact.
#[test]
fn subnormal_targets_splat_finite_values() {
    struct Check(u32);
    impl Splat for Check {
        fn splat(&mut self, _film: Vec2, value: Vec3) {
            assert!(
                is_finite3(value) && value.min_element() >= 0.0,
                "splat {value}"
            );
            self.0 += 1;
        }
        fn splat_independent(&mut self, film: Vec2, value: Vec3) {
            self.splat(film, value);
        }
    }
    let scene = room();
    let tracer = PathTracer::default();
    let config = PssmltConfig::default();
    let mut chain =
        PssmltChain::<8>::bootstrap(&scene, &PssmltConfig { tracer, ..config }, 1, 1, 200).unwrap();
    let mut splats = Check(0);
    let mut kept = 0;
    for tiny in [1e-39f32, 1e-44, f32::from_bits(1)] {
        // Red only: luminance 0.2126 · r, r chosen so that f* is
        // subnormal. Each step from that state; the ones that keep it
        // (a < 1, e.g. a zero proposal) splat it with weight 1 − a.
        for _ in 0..200 {
            chain.contribution = Vec3::new(tiny / 0.2126, 0.0, 0.0);
            chain.target = luminance(chain.contribution);
            assert!(chain.target > 0.0 && chain.target < f32::MIN_POSITIVE);
            let out = chain.mutate(&scene, &mut splats);
            kept += (out.acceptance < 1.0) as u32;
        }
    }
    assert!(kept > 10, "only {kept} steps splatted the subnormal state");
    scene.assert_clean();
}
