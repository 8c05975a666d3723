//! Prints the topics of a ROS1 bag and a summary of its LaserScan topics.
//! `cargo run -p idtrack-io --example bag_info -- BAG`
use idtrack_io::{bag::LASER_SCAN, Bag};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).ok_or("usage: bag_info BAG")?;
    let bag = Bag::open(&path)?;
    for t in bag.topics() {
        println!("{:<32} {:<28} {:>7}", t.topic, t.msg_type, t.count);
        if t.msg_type == LASER_SCAN {
            let mut first = None;
            let mut n = 0;
            let mut last = None;
            for m in bag.scans(&t.topic)? {
                let m = m?;
                n += 1;
                if first.is_none() {
                    first = Some(m.clone());
                }
                last = Some(m);
            }
            if let (Some(f), Some(l)) = (first, last) {
                let s = &f.value;
                println!(
                    "  {n} scans, seq {}..{}, frame `{}`, {} beams, angle_min {:.4} inc {:.5} ({:.3} deg) fov {:.1} deg, range [{}, {}], scan_time {}, {} intensities, stamps {}..{} ({:.1} s)",
                    f.header.seq, l.header.seq, f.header.frame_id, s.ranges.len(), s.angle_min, s.angle_increment,
                    s.angle_increment.to_degrees(), (s.angle_max() - s.angle_min as f64).to_degrees(), s.range_min, s.range_max, s.scan_time,
                    s.intensities.len(), f.value.stamp, l.value.stamp, l.value.stamp.secs_since(f.value.stamp)
                );
            }
        }
    }
    Ok(())
}
