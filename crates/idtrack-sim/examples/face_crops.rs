//! Developer tool: write every face crop of `assets/faces.toml` side by side into one PNG, to check
//! the boxes by eye. `cargo run -p idtrack-sim --example face_crops -- out.png`
fn main() {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "face_crops.png".into());
    let set = idtrack_sim::faces::FaceSet::embedded().expect("built-in photos");
    let tile = 96u32;
    let mut canvas = image::RgbImage::new(tile * set.faces.len().max(1) as u32, tile);
    for (i, f) in set.faces.iter().enumerate() {
        let small =
            image::imageops::resize(&f.crop, tile, tile, image::imageops::FilterType::Triangle);
        image::imageops::overlay(&mut canvas, &small, (i as u32 * tile) as i64, 0);
        println!("{i}: {} {}", f.name, f.photo);
    }
    canvas.save(out).expect("save");
}
