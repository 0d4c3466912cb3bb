//! The two demo streams: every pixel checked against an independent f64 model,
//! and their cost reports snapshotted.

use pfman_sim::asm::run_text;
use pfman_sim::*;

fn load(name: &str) -> String {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/sim")
        .join(name);
    std::fs::read_to_string(p).expect("fixture")
}

const STEP: f64 = 1.0 / 256.0;

#[test]
fn sphere_is_lambert_at_every_pixel() {
    let (asm, region, report) = run_text(
        &load("sphere.pfs"),
        &Preset::pixelflow(),
        (0, 0),
        &RunOptions::default(),
    )
    .unwrap();
    let color = region.output("color").expect("color channel").to_vec();
    assert_eq!(color.len(), 3);
    let albedo = [1.0, 0.7, 0.4];
    let l = [-0.36f64, -0.48, 0.8];
    let mut inside = 0;
    for pe in 0..region.pes() {
        let (x, y) = region.screen_pos(pe);
        let (dx, dy) = ((x - 64) as f64, (y - 32) as f64);
        let q = 784.0 - dx * dx - dy * dy;
        for (c, f) in color.iter().enumerate() {
            let got = num::to_f64(region.read(pe, *f), f.fmt);
            if q < 0.0 {
                assert_eq!(got, 0.0, "outside pixel ({x},{y}) was written");
            } else {
                let n = [dx / 28.0, dy / 28.0, q.sqrt() / 28.0];
                let lam = (n[0] * l[0] + n[1] * l[1] + n[2] * l[2]).max(0.0);
                let want = albedo[c] * lam;
                assert!(
                    (got - want).abs() <= STEP,
                    "pixel ({x},{y}) channel {c}: {got} vs analytic {want}"
                );
            }
        }
        if q >= 0.0 {
            inside += 1;
        }
    }
    // the disc of radius 28 holds about π·28² pixels
    assert!((2400..2540).contains(&inside), "{inside}");
    // the centre exactly
    let centre = region.pe_index(64, 32).unwrap();
    let r = asm.labels["r"];
    assert!((num::to_f64(region.read(centre, r), r.fmt) - 0.8).abs() <= STEP);
    insta::assert_snapshot!("sphere_report", report.to_string());
}

#[test]
fn triangle_interpolates_its_corners() {
    let (_, region, report) = run_text(
        &load("triangle.pfs"),
        &Preset::pixelflow(),
        (0, 0),
        &RunOptions::default(),
    )
    .unwrap();
    let color = region.output("color").expect("color channel").to_vec();
    let v = [(12.0, 6.0), (116.0, 18.0), (44.0, 58.0)];
    let edge = |a: (f64, f64), b: (f64, f64), x: f64, y: f64| {
        (b.0 - a.0) * (y - a.1) - (b.1 - a.1) * (x - a.0)
    };
    let area = edge(v[0], v[1], v[2].0, v[2].1);
    let mut inside = 0;
    for pe in 0..region.pes() {
        let (x, y) = region.screen_pos(pe);
        let (x, y) = (x as f64, y as f64);
        let w = [
            edge(v[1], v[2], x, y) / area,
            edge(v[2], v[0], x, y) / area,
            edge(v[0], v[1], x, y) / area,
        ];
        let is_in = w.iter().all(|&w| w >= 0.0);
        inside += is_in as usize;
        for (c, f) in color.iter().enumerate() {
            let got = num::to_f64(region.read(pe, *f), f.fmt);
            let want = if is_in { w[c].min(255.0 / 256.0) } else { 0.0 };
            assert!(
                (got - want).abs() <= STEP,
                "pixel ({x},{y}) channel {c}: {got} vs {want}"
            );
        }
    }
    assert!(inside > 2000, "{inside}");
    insta::assert_snapshot!("triangle_report", report.to_string());
}

#[test]
fn pxpl5_backing_store_round_trip() {
    let text = "let a = m[0:16] u.fixed<16,0>\nlet c = m[16:16] u.fixed<16,0>\nlin a, #1, #2, #3\nstore b[4000:16], a\nmov a, #0\nload c, b[4000:16]\n";
    let (_, region, report) =
        run_text(text, &Preset::pxpl5(), (128, 0), &RunOptions::default()).unwrap();
    let pe = region.pe_index(5, 7).unwrap();
    let c = Field::fixed(16, FixedFmt::u(16, 0));
    assert_eq!(region.read(pe, c), (128 + 5) + 2 * 7 + 3);
    // 2 backing transfers of 16 bits at 8·⌈16/1⌉ cycles each
    assert_eq!(report.by_class["backing"], (2, 256));
}
