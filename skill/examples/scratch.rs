use pushoff_skill::{analysis::*, synth::*};
fn main() {
    let cfg = SynthConfig::default();
    let subs = cfg.subjects();
    for s in &subs { if false { println!("{} {:?} {:.1} kg {:.3} m imp {:.2} f {:.2} dp {:.2}", s.subject.id, s.subject.sex, s.subject.mass_kg, s.subject.height_m, s.impulse_scale, s.force_scale, s.momentum_scale); } }
    let t = std::time::Instant::now();
    let study = synthesize_study(&cfg).unwrap();
    println!("synth {:?}", t.elapsed());
    let settings = AnalysisSettings::default();
    let t = std::time::Instant::now();
    let an: Vec<_> = study.iter().map(|(r, _)| analyze(r, &settings)).collect();
    println!("analyze {:?}", t.elapsed());
    let mut worst_j = 0.0f64; let mut worst_com = 0.0f64;
    for ((r, tr), a) in study.iter().zip(&an) {
        let a = match a { Ok(a) => a, Err(e) => { println!("ERR {e}"); continue; } };
        let ej = (a.jn_ns - tr.wall_impulse_n_ns).abs() / tr.wall_impulse_n_ns;
        worst_j = worst_j.max(ej);
        let rms = (a.com_m.iter().zip(&tr.com_m).map(|(x, y)| (0..3).map(|k| (x[k]-y[k]).powi(2)).sum::<f64>()).sum::<f64>() / a.com_m.len() as f64).sqrt();
        worst_com = worst_com.max(rms);
        if false {
            println!("{} J {:.2}/{:.2} peak {:.1}/{:.1} dp {:.2}/{:.2} t0 {:.3}/{:.3} tf {:.3}/{:.3} com rms {:.2} mm angle {:.1} head {:.1} disp {:?} reach {:.3}", r.name, a.jn_ns, tr.wall_impulse_n_ns, a.peak_force_n, tr.peak_force_n, a.dptn_ns, tr.delta_p_tn_ns, a.contact_s[0], tr.contact_s[0], a.contact_s[1], tr.contact_s[1], rms*1e3, a.push_off_angle_deg, a.heading_end_deg, a.displacement_m, a.arm_reach_m);
        }
    }
    println!("worst J rel {:.4} worst com rms {:.2} mm", worst_j, worst_com*1e3);
    let ok: Vec<_> = an.into_iter().filter_map(|a| a.ok()).collect();
    let rows = table1(&ok);
    let _ = rows;
    let t = std::time::Instant::now();
    let lib = pushoff_skill::fit::fit_library(&ok, "synth", settings.describe()).unwrap();
    println!("fit {:?}", t.elapsed());
    for s in &lib.skills { println!("{} dur {:.3}±{:.3} hand rms {:?} force rms {:?} w {:.2} {:.2} {:.2} free {:?} tgt {:?} sh {:?} reach {:.3}", s.condition, s.duration_s.mean, s.duration_s.std, s.hand_in_com.rms_m, s.force_in_com.rms_n, s.force_in_com.x.w_rad, s.force_in_com.y.w_rad, s.force_in_com.z.w_rad, s.freemotion_hand_in_com_m, s.targets, s.human.shoulder_in_com_m, s.human.arm_reach_m); }
    let s = &lib.skills[1];
    for i in 0..=10 { let t = i as f64 / 10.0; println!("t {t:.1} hand {:?} F {:?}", s.hand_in_com.eval(t), s.force_in_com.eval(t)); }
}
#[allow(dead_code)]
fn unused() {}
