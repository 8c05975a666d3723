//! Developer tool: write a downscaled PNG of a photo with a labelled grid, to read face boxes off.
//! `cargo run -p idtrack-sim --example face_grid -- in.jpg out.png`
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let img = image::open(&a[1]).expect("open").to_rgb8();
    let (w, h) = img.dimensions();
    let scale = (800.0 / w.max(h) as f64).min(1.0);
    let nw = (w as f64 * scale) as u32;
    let nh = (h as f64 * scale) as u32;
    let mut s = image::imageops::resize(&img, nw, nh, image::imageops::FilterType::Triangle);
    let step: u32 = if w > 1000 { 100 } else { 50 };
    // Vertical then horizontal grid lines, every `step` photo pixels (red every fifth).
    for (along_x, extent) in [(true, w), (false, h)] {
        for g in (0..extent).step_by(step as usize) {
            let c = if g % (step * 5) == 0 {
                [255, 0, 0]
            } else {
                [0, 255, 0]
            };
            let p = (g as f64 * scale) as u32;
            let n = if along_x { nh } else { nw };
            for q in 0..n {
                let (x, y) = if along_x {
                    (p.min(nw - 1), q)
                } else {
                    (q, p.min(nh - 1))
                };
                s.put_pixel(x, y, image::Rgb(c));
            }
        }
    }
    println!("{w}x{h} grid step {step} (red every {})", step * 5);
    s.save(&a[2]).expect("save");
}
