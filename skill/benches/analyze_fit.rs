//! Benchmark: analyse and fit all 594 recordings of the synthetic study on one core
//! (target: at most 1 s, DESIGN.md section 10). Prints a table.
//!
//! Run with `cargo bench -p pushoff-skill --bench analyze_fit`.

use std::time::Instant;

/// DESIGN.md section 10: analysis + fit of 594 recordings, s.
const TARGET_S: f64 = 1.0;

use pushoff_skill::{
    AnalysisSettings, SynthConfig, analyze, fit_library, recording_from_mcap, recording_to_mcap, synthesize_study,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // One core: rayon's global pool gets a single thread.
    let _ = rayon::ThreadPoolBuilder::new().num_threads(1).build_global();
    let study = synthesize_study(&SynthConfig::default())?;
    let recordings: Vec<_> = study.into_iter().map(|(r, _)| r).collect();
    let settings = AnalysisSettings::default();
    let runs = 3;
    let mut rows = Vec::new();
    for run in 0..runs {
        let t = Instant::now();
        let analyses = recordings.iter().map(|r| analyze(r, &settings)).collect::<Result<Vec<_>, _>>()?;
        let t_analyze = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let lib = fit_library(&analyses, "bench", settings.describe())?;
        let t_fit = t.elapsed().as_secs_f64();
        assert_eq!(lib.skills.len(), 18);
        rows.push((run + 1, t_analyze, t_fit));
    }
    // Decoding the MCAP files is the other half of `pushoff analyze`; shown for reference.
    let bytes = recordings.iter().map(|r| recording_to_mcap(r, None)).collect::<Result<Vec<_>, _>>()?;
    let t = Instant::now();
    for b in &bytes {
        let _ = recording_from_mcap(std::path::Path::new("bench.mcap"), b)?;
    }
    let t_decode = t.elapsed().as_secs_f64();

    println!("analyse + fit of {} recordings, 1 thread (target <= {TARGET_S} s)", recordings.len());
    println!("| run | analyse (s) | fit (s) | analyse + fit (s) |");
    println!("|---|---|---|---|");
    for (run, a, f) in &rows {
        println!("| {run} | {a:.3} | {f:.3} | {:.3} |", a + f);
    }
    let best = rows.iter().map(|(_, a, f)| a + f).fold(f64::INFINITY, f64::min);
    println!(
        "best analyse + fit: {best:.3} s ({})",
        if best <= TARGET_S { "meets the target" } else { "MISSES the target" }
    );
    println!("MCAP decode of the same recordings (not part of the target): {t_decode:.3} s");
    Ok(())
}
