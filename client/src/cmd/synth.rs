//! `pushoff synth`.

use pushoff_proto::outln;
use std::path::Path;
use std::time::Instant;

use anyhow::Context as _;
use pushoff_skill::{SynthConfig, synthesize_push, write_recording};
use rayon::prelude::*;

/// Writes the synthetic study into `out`; returns the number of recordings.
pub fn run(out: &Path, seed: u64) -> anyhow::Result<usize> {
    let start = Instant::now();
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let config = SynthConfig { seed, ..SynthConfig::default() };
    config.validate()?;
    let subjects = config.subjects();
    let jobs: Vec<_> = (0..subjects.len())
        .flat_map(|s| config.conditions.iter().flat_map(move |c| (1..=config.repetitions).map(move |r| (s, *c, r))))
        .collect();
    let bar = crate::cmd::progress(jobs.len(), "synth");
    let bytes: u64 = jobs
        .par_iter()
        .map(|(s, c, r)| -> anyhow::Result<u64> {
            let (rec, truth) = synthesize_push(&config, &subjects[*s], *s, c, *r)?;
            let path = out.join(format!("{}.mcap", rec.name));
            write_recording(&path, &rec, Some(&truth))?;
            bar.inc(1);
            Ok(std::fs::metadata(&path).map_or(0, |m| m.len()))
        })
        .sum::<anyhow::Result<u64>>()?;
    bar.finish_and_clear();
    let males = subjects.iter().filter(|s| s.subject.sex == pushoff_proto::Sex::Male).count();
    outln!(
        "synth: wrote {} recordings ({} subjects: {} male, {} female; {} conditions x {} repetitions; seed {seed}) to {} ({:.1} MB) in {:.1} s",
        jobs.len(),
        subjects.len(),
        males,
        subjects.len() - males,
        config.conditions.len(),
        config.repetitions,
        out.display(),
        bytes as f64 / 1e6,
        start.elapsed().as_secs_f64()
    );
    Ok(jobs.len())
}
