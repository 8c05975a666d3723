//! Limits that bound what one crafted input can make a reader allocate. Readers check declared
//! sizes against these and against the bytes actually present before allocating anything.

/// Largest chunk a reader decompresses, and largest record it accepts, in bytes (MCAP chunks and
/// ROS1 bag chunks). A chunk holds at least one message, so this also bounds one message: 256 MiB
/// is ten 4K colour frames, far above the 4 MiB chunks this crate and rosbag2 write and the
/// 768 KiB chunks of `rosbag record`. A reader holds about one decompressed chunk.
pub const MAX_CHUNK_BYTES: u64 = 256 << 20;

/// Largest image a reader converts, in pixels (8192 x 8192), and the most rows or columns. Far
/// above any camera (a 4K frame is 8.3 Mpx); a converted image is at most 256 MiB, so it fits a
/// chunk.
pub const MAX_IMAGE_PIXELS: u64 = 1 << 26;
