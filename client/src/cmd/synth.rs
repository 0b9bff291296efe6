//! `pushoff synth`.

use pushoff_proto::outln;
use std::path::Path;
use std::time::Instant;

use pushoff_skill::SynthConfig;

/// Writes the synthetic study into `out`; returns the number of recordings.
pub fn run(out: &Path, seed: u64) -> anyhow::Result<usize> {
    let start = Instant::now();
    let config = SynthConfig { seed, ..SynthConfig::default() };
    let subjects = config.subjects();
    let total = subjects.len() * config.conditions.len() * config.repetitions as usize;
    let bar = crate::cmd::progress(total, "synth");
    let result = pushoff_skill::study::synthesize_to(out, &config, &|| bar.inc(1));
    bar.finish_and_clear();
    let (n, bytes) = result?;
    let males = subjects.iter().filter(|s| s.subject.sex == pushoff_proto::Sex::Male).count();
    outln!(
        "synth: wrote {n} recordings ({} subjects: {} male, {} female; {} conditions x {} repetitions; seed {seed}) to {} ({:.1} MB) in {:.1} s",
        subjects.len(),
        males,
        subjects.len() - males,
        config.conditions.len(),
        config.repetitions,
        out.display(),
        bytes as f64 / 1e6,
        start.elapsed().as_secs_f64()
    );
    Ok(n)
}
