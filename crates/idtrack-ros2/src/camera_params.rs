//! The camera's and the faces' parameters (see [`crate::params`] for the file format):
//! * topics: `image_topic` (default `/camera/camera/color/image_raw`, `rgb8` or `bgr8`),
//!   `depth_topic` (`/camera/camera/aligned_depth_to_color/image_raw`, `16UC1` mm or `32FC1`
//!   m), `camera_info_topic` (`/camera/camera/color/camera_info`): the RealSense ROS 2
//!   wrapper's names, its namespace doubled;
//! * `faces.enabled` (default true): run the face networks on the colour images (they need
//!   `idtrack models install`); false: the camera's depth only, people stay anonymous;
//! * `faces.gallery`: a gallery from `idtrack face enroll` (default: the built-in enrolment
//!   photos, as `idtrack identify`), `faces.models_dir` (default: `idtrack models install`'s),
//!   both relative to the parameter file's folder;
//! * `max_image_pixels` (default 3840 x 2160): a bigger image is skipped and counted;
//! * `camera_from_tf` (default true): the camera's mount from the transform tree (`base_frame`
//!   <- the images' optical frame), else the config's `mounts.camera`.

use crate::params::ParamsError;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CameraSettings {
    pub image_topic: String,
    pub depth_topic: String,
    pub camera_info_topic: String,
    pub faces_enabled: bool,
    pub gallery: Option<PathBuf>,
    pub models_dir: Option<PathBuf>,
    pub max_image_pixels: u64,
    pub camera_from_tf: bool,
}

impl Default for CameraSettings {
    fn default() -> Self {
        CameraSettings {
            image_topic: "/camera/camera/color/image_raw".into(),
            depth_topic: "/camera/camera/aligned_depth_to_color/image_raw".into(),
            camera_info_topic: "/camera/camera/color/camera_info".into(),
            faces_enabled: true,
            gallery: None,
            models_dir: None,
            max_image_pixels: 3840 * 2160,
            camera_from_tf: true,
        }
    }
}

/// The parameters of this module, for error messages.
pub const CAMERA_PARAMETERS: &str = "image_topic, depth_topic, camera_info_topic, faces.enabled, \
                                     faces.gallery, faces.models_dir, max_image_pixels, \
                                     camera_from_tf";

impl CameraSettings {
    /// The topics, as `(parameter, name)`.
    pub fn topics(&self) -> [(&'static str, &str); 3] {
        [
            ("image_topic", &self.image_topic),
            ("depth_topic", &self.depth_topic),
            ("camera_info_topic", &self.camera_info_topic),
        ]
    }

    fn topic_mut(&mut self, name: &str) -> Option<&mut String> {
        Some(match name {
            "image_topic" => &mut self.image_topic,
            "depth_topic" => &mut self.depth_topic,
            "camera_info_topic" => &mut self.camera_info_topic,
            _ => return None,
        })
    }

    /// Sets `key` if it is one of this module's; `Ok(false)` when it is not.
    pub(crate) fn set(
        &mut self,
        key: &str,
        v: &serde_yaml::Value,
        file: &Path,
    ) -> Result<bool, ParamsError> {
        let err = |message: &str| ParamsError::Key {
            file: file.display().to_string(),
            key: key.into(),
            message: message.into(),
        };
        let string = || v.as_str().ok_or_else(|| err("expected a string"));
        let boolean = || v.as_bool().ok_or_else(|| err("expected true or false"));
        let path = || string().map(|p| crate::params::beside(file, p));
        if let Some(field) = self.topic_mut(key) {
            *field = crate::params::topic(string()?).map_err(|m| err(&m))?;
            return Ok(true);
        }
        match key {
            "faces.enabled" => self.faces_enabled = boolean()?,
            "faces.gallery" => self.gallery = Some(path()?),
            "faces.models_dir" => self.models_dir = Some(path()?),
            "camera_from_tf" => self.camera_from_tf = boolean()?,
            "max_image_pixels" => {
                self.max_image_pixels = v
                    .as_u64()
                    .filter(|n| *n > 0)
                    .ok_or_else(|| err("expected a positive whole number"))?
            }
            _ => return Ok(false),
        }
        Ok(true)
    }

    /// Renames the topic now called `from` or by default called `from`; `false` when no
    /// camera topic is.
    pub(crate) fn remap(&mut self, from: &str, to: &str) -> bool {
        let hit =
            crate::params::topic_param(&self.topics(), &CameraSettings::default().topics(), from);
        match hit.and_then(|p| self.topic_mut(p)) {
            Some(t) => {
                *t = to.into();
                true
            }
            None => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::params::tests::load;
    use crate::params::NodeSettings;
    use std::path::Path;

    #[test]
    fn camera_parameters_set_topics_faces_and_limits() {
        let s = load(
            "idtrack:\n  ros__parameters:\n    image_topic: /cam/rgb\n    faces:\n      \
             enabled: false\n      gallery: people.json\n    max_image_pixels: 1000\n    \
             camera_from_tf: false\n",
        )
        .unwrap();
        let c = &s.camera;
        assert_eq!(c.image_topic, "/cam/rgb");
        assert_eq!(
            c.depth_topic,
            "/camera/camera/aligned_depth_to_color/image_raw"
        );
        assert!(!c.faces_enabled && !c.camera_from_tf);
        assert_eq!(c.gallery.as_deref(), Some(Path::new("/robot/people.json")));
        assert_eq!(c.max_image_pixels, 1000);
        for bad in [
            "max_image_pixels: 0",
            "faces:\n      enabled: 1",
            "depth_topic: 'a b'",
        ] {
            let e = load(&format!("idtrack:\n  ros__parameters:\n    {bad}\n"))
                .unwrap_err()
                .to_string();
            assert!(e.contains("/robot/params.yaml"), "{e}");
        }
        let e = load("idtrack:\n  ros__parameters:\n    faces:\n      enable: true\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`faces.enable`") && e.contains("faces.enabled"),
            "{e}"
        );
    }

    #[test]
    fn camera_topics_are_remappable_by_default_or_current_name() {
        let mut s = NodeSettings::default();
        s.remap(&[
            "/camera/camera/color/image_raw:=/rgb".into(),
            "/rgb:=/rgb2".into(),
            "camera/camera/color/camera_info:=/info".into(),
        ])
        .unwrap();
        assert_eq!(s.camera.image_topic, "/rgb2");
        assert_eq!(s.camera.camera_info_topic, "/info");
        assert!(s.remap(&["/depth:=/x".into()]).is_err());
    }
}
