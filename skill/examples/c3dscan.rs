fn main() {
    let mut files: Vec<_> = std::fs::read_dir("/work/shared/data/c3d").unwrap().map(|f| f.unwrap().path()).filter(|p| p.extension().map_or(false, |e| e == "c3d")).collect();
    files.sort();
    for p in files {
        match pushoff_skill::inspect_c3d(&p) {
            Err(e) => println!("ERR {e}"),
            Ok(i) => println!("{}: {} frames @ {} Hz, {} points ({}), {} analog @ {} Hz, platforms {:?}", p.file_name().unwrap().to_string_lossy(), i.frames, i.point_rate_hz, i.n_points, i.point_units, i.n_analog, i.analog_rate_hz, i.platforms.iter().map(|q| (q.plate_type, q.calibrated, q.peak_fz_n.round())).collect::<Vec<_>>()),
        }
        let bytes = std::fs::read(&p).unwrap();
        for frac in [0.3, 0.6, 0.95] {
            let cut = (bytes.len() as f64 * frac) as usize;
            let t = std::env::temp_dir().join("cut.c3d");
            std::fs::write(&t, &bytes[..cut]).unwrap();
            match pushoff_skill::inspect_c3d(&t) { Err(e) => println!("   cut {frac}: {e}"), Ok(i) => println!("   cut {frac}: LOADED {} frames", i.frames) }
        }
    }
}
