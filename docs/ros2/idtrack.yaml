# idtrack node's parameters for a robot with an RPLIDAR (/scan in frame `laser`) and a RealSense
# D435 (ros2 launch realsense2_camera rs_launch.py align_depth.enable:=true).
#   idtrack node --params docs/ros2/idtrack.yaml
# Every key is optional; the values here are the defaults but for follow.mode and follow.target.
# The full list: docs/ros2.md.
idtrack:
  ros__parameters:
    scan_topic: /scan
    odom_topic: /odom
    people_topic: /people
    base_frame: base_link
    fixed_frame: ""                    # "": the base pose from /odom; `map`: from /tf (map <- base_link)
    image_topic: /camera/camera/color/image_raw
    depth_topic: /camera/camera/aligned_depth_to_color/image_raw
    camera_info_topic: /camera/camera/color/camera_info
    faces:
      enabled: true                    # false: laser and depth only, no face networks
    hri:
      enabled: true                    # the REP 155 topics under /humans/persons
    markers_enabled: true              # /idtrack/markers for rviz2 -d docs/ros2/idtrack.rviz
    max_scan_beams: 100000
    max_image_pixels: 8294400
    follow:
      mode: off                        # closest, target or face to publish /cmd_vel
      target: ""                       # a name, or at run time on /idtrack/follow_target
      max_scan_age_s: 0.5
