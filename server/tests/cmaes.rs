//! CMA-ES against the behaviour of the reference implementation (pycma): targets reached and
//! median evaluation counts over 11 seeds on standard test functions; bounds; checkpointing.

// Test helpers outside #[test] functions may unwrap too: a panic is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use pushoff_server::{Cmaes, CmaesConfig, TellError};

fn sphere(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

fn ellipsoid(x: &[f64]) -> f64 {
    let n = x.len();
    x.iter().enumerate().map(|(i, v)| 1e6f64.powf(i as f64 / (n - 1).max(1) as f64) * v * v).sum()
}

fn rosenbrock(x: &[f64]) -> f64 {
    x.windows(2).map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2)).sum()
}

/// Evaluations until the best value is below 1e-8 (None if not within `max_evals`).
fn evals_to_target(f: fn(&[f64]) -> f64, n: usize, seed: u64, max_evals: u64) -> Option<u64> {
    let mut es = Cmaes::new(CmaesConfig {
        campaign: "t".into(),
        x0: vec![0.1; n],
        sigma0: 0.1,
        bounds: vec![],
        lambda: None,
        seed,
    });
    while es.evaluations() < max_evals {
        for c in es.ask() {
            let v = f(&c.x);
            es.tell(&c.id, v).unwrap();
            if v < 1e-8 {
                return Some(es.evaluations());
            }
        }
    }
    None
}

fn median_evals(f: fn(&[f64]) -> f64, n: usize) -> u64 {
    let mut counts: Vec<u64> =
        (0..11).map(|s| evals_to_target(f, n, 1000 + s, 200_000).expect("target reached")).collect();
    counts.sort_unstable();
    counts[5]
}

#[test]
fn reaches_1e_8_with_reference_like_evaluation_counts() {
    for n in [2, 10] {
        assert!(evals_to_target(sphere, n, 1, 100_000).is_some(), "sphere {n}-D");
    }
    for (name, f, n, reference) in [
        ("rosenbrock 2-D", rosenbrock as fn(&[f64]) -> f64, 2, 480.0),
        ("ellipsoid 2-D", ellipsoid, 2, 426.0),
        ("ellipsoid 10-D", ellipsoid, 10, 3970.0),
        ("rosenbrock 10-D", rosenbrock, 10, 5055.0),
    ] {
        let m = median_evals(f, n) as f64;
        eprintln!("{name}: median {m} evaluations (reference {reference})");
        assert!(m <= 1.5 * reference && m >= reference / 1.5, "{name}: median {m} vs reference {reference}");
    }
}

#[test]
fn optimum_on_a_bound_converges_to_the_bound() {
    // min (x0 - 2)^2 + (x1 + 0.5)^2 with x0 in [-1, 1]: the optimum is x0 = 1 (on the bound).
    let mut es = Cmaes::new(CmaesConfig {
        campaign: "b".into(),
        x0: vec![0.0, 0.0],
        sigma0: 0.3,
        bounds: vec![[-1.0, 1.0], [-1.0, 1.0]],
        lambda: None,
        seed: 4,
    });
    for _ in 0..300 {
        for c in es.ask() {
            assert!(c.x.iter().all(|v| (-1.0..=1.0).contains(v)), "asked outside the bounds: {:?}", c.x);
            let f = (c.x[0] - 2.0).powi(2) + (c.x[1] + 0.5).powi(2);
            es.tell(&c.id, f).unwrap();
        }
    }
    let m = es.mean();
    assert!((m[0] - 1.0).abs() < 1e-3, "{m:?}");
    assert!((m[1] + 0.5).abs() < 1e-4, "{m:?}");
}

#[test]
fn restored_state_continues_identically() {
    let config =
        CmaesConfig { campaign: "c".into(), x0: vec![0.1; 5], sigma0: 0.1, bounds: vec![], lambda: None, seed: 9 };
    let mut a = Cmaes::new(config);
    let run = |es: &mut Cmaes, gens: usize| {
        for _ in 0..gens {
            for c in es.ask() {
                let f = rosenbrock(&c.x);
                // The candidate told before the checkpoint is re-asked; it is refused as a duplicate.
                match es.tell(&c.id, f) {
                    Ok(()) | Err(TellError::Duplicate { .. }) => {}
                    Err(e) => panic!("{e}"),
                }
            }
        }
    };
    run(&mut a, 20);
    // Mid-generation checkpoint: some candidates told, some pending.
    let cands = a.ask();
    a.tell(&cands[0].id, rosenbrock(&cands[0].x)).unwrap();
    let saved = serde_json::to_string(&a.to_state()).unwrap();
    let mut b = Cmaes::from_state(serde_json::from_str(&saved).unwrap()).unwrap();
    assert_eq!(b.ask(), a.ask(), "same pending candidates after restore");
    run(&mut a, 30);
    run(&mut b, 30);
    assert_eq!(a, b);
    assert_eq!(serde_json::to_string(&a.to_state()).unwrap(), serde_json::to_string(&b.to_state()).unwrap());
}

#[test]
fn tells_are_checked_and_generations_close_early() {
    let mut es = Cmaes::new(CmaesConfig {
        campaign: "e".into(),
        x0: vec![0.5, 0.5],
        sigma0: 0.2,
        bounds: vec![],
        lambda: None,
        seed: 2,
    });
    let cands = es.ask();
    assert_eq!(cands.len(), 6, "default population for 2 parameters");
    assert!(cands.iter().enumerate().all(|(i, c)| c.id.generation == 0 && c.id.index == i && c.id.campaign == "e"));
    let mut wrong = cands[0].id.clone();
    wrong.campaign = "other".into();
    assert!(matches!(es.tell(&wrong, 1.0), Err(TellError::WrongCampaign { .. })));
    assert!(matches!(es.tell(&cands[0].id, f64::NAN), Err(TellError::NotFinite(_))));
    es.tell(&cands[0].id, 1.0).unwrap();
    assert!(matches!(es.tell(&cands[0].id, 1.0), Err(TellError::Duplicate { .. })));
    // 4 of 6 is below 85 %: refused; 5 of 6 closes the generation, the late one is refused.
    for c in &cands[1..4] {
        es.tell(&c.id, sphere(&c.x)).unwrap();
    }
    assert!(matches!(es.close_generation(0.85), Err(TellError::TooFew { told: 4, total: 6, need: 6 })));
    es.tell(&cands[4].id, sphere(&cands[4].x)).unwrap();
    es.close_generation(0.8).unwrap();
    assert_eq!(es.generation(), 1);
    assert!(matches!(es.tell(&cands[5].id, 0.0), Err(TellError::NotPending { generation: 0, current: 1, .. })));
    // A re-asked generation keeps its candidates.
    let g1 = es.ask();
    assert_eq!(es.ask(), g1);
    assert!(g1.iter().all(|c| c.id.generation == 1));
}
