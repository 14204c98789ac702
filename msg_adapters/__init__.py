"""msg_adapters: pure functions between flame_sim's engine arrays and ROS 2 messages.

No node, no rclpy.init: only the message packages are imported, so recordings (MCAP) and tests
use the same conversions as the live node. Stable API:

Point clouds (sensor_msgs/PointCloud2; fields x, y, z, temperature [K], fuel, rgb, float32,
little-endian, dense, point_step 24; rgb = uint32 0x00RRGGBB bits as float32, black-body ramp):
  pointcloud_from_flame(positions, temperature_k, fuel, frame_id="", stamp=0.0, header=None,
                        rgb8=None) -> PointCloud2
  pointcloud_from_sim(sim, frame_id="", stamp=None) -> PointCloud2   (stamp: sim.time)
  flame_from_pointcloud(msg) -> FlameCloud(positions, temperature, fuel, rgb8, frame_id,
                                           stamp_ns)
  structured_from_pointcloud(msg) -> numpy structured array of any PointCloud2
  flame_points_array(positions, temperature_k, fuel, rgb8=None) -> structured (n,) array
  flame_point_fields(), pack_rgb(rgb8), unpack_rgb(packed), FIELD_NAMES, POINT_STEP,
  FLAME_DTYPE
Poses and wind (ValueError with the reason on NaN/inf, zero quaternion, unusable frame_id):
  pose_from_msg(PoseStamped | Pose, accepted_frames=None, what="pose")
      -> (position (3,), quaternion xyzw (4,), normalised)
  pose_stamped(position, quaternion_xyzw=(0, 0, 0, 1), frame_id="", stamp=0.0) -> PoseStamped
  wind_from_msg(Vector3Stamped | Vector3, accepted_frames=None, max_speed=None, what="wind")
      -> (3,) m/s
  vector3_stamped(vector, frame_id="", stamp=0.0) -> Vector3Stamped
  check_frame(frame_id, accepted_frames, what), yaw_quaternion(yaw_rad)
Time (stamp arguments accept float seconds, int nanoseconds or a builtin_interfaces/Time):
  time_from_seconds(s), time_from_nanoseconds(ns), to_time(stamp), seconds_from_time(t),
  nanoseconds_from_time(t), make_header(frame_id, stamp), clock_from_seconds(s) -> Clock
Solids as shapes (visualization_msgs/MarkerArray, one CUBE/SPHERE/CYLINDER per solid):
  solid_markers(solids, frame_id="", stamp=0.0, namespace="solids") -> MarkerArray
      solids: (name, shape, size, position, quaternion xyzw, rgba 0..1)
  shape_marker_type_and_scale(shape, size) -> (Marker type, Vector3 full extents)
Sensors (images row-major, little-endian; Temperature in Celsius, converted from kelvin):
  image_msg(array, encoding '32FC1' | 'rgb8' | 'mono8', frame_id="", stamp=0.0) -> Image
  array_from_image(msg) -> (height, width[, 3]) array
  camera_info_msg(width, height, k, p=None, frame_id="", stamp=0.0) -> CameraInfo
  camera_info_from_camera(PinholeCamera, frame_id="", stamp=0.0) -> CameraInfo
  intrinsics_from_camera_info(msg) -> (width, height, K, P)
  temperature_msg(kelvin, frame_id="", stamp=0.0, variance=0.0) -> Temperature (Celsius)
  kelvin_from_temperature(msg) -> kelvin; KELVIN_AT_0_CELSIUS
  heat_flux_msg(flux_w_m2 (3,), frame_id="", stamp=0.0) -> Vector3Stamped
Diagnostics:
  diagnostics_from_statistics(stats, stamp=0.0, name=..., hardware_id="flame_sim",
                              level=None, message=None, extra=None) -> DiagnosticArray
  diagnostics_to_dict(msg) -> {status name: {key: value, "_level": int, "_message": str}}
  OK, WARN, ERROR, STALE (DiagnosticStatus levels)
"""
from .diagnostics import (DEFAULT_KEYS, ERROR, OK, STALE, WARN, diagnostics_from_statistics,
                          diagnostics_to_dict)
from .geometry import (check_frame, pose_from_msg, pose_stamped, vector3_stamped,
                       wind_from_msg, yaw_quaternion)
from .markers import shape_marker_type_and_scale, solid_markers
from .pointcloud import (FIELD_NAMES, FLAME_DTYPE, POINT_STEP, FlameCloud,
                         flame_from_pointcloud, flame_point_fields, flame_points_array,
                         pack_rgb, pointcloud_from_flame, pointcloud_from_sim,
                         structured_from_pointcloud, unpack_rgb)
from .sensors import (KELVIN_AT_0_CELSIUS, array_from_image, camera_info_from_camera,
                      camera_info_msg, heat_flux_msg, image_msg, intrinsics_from_camera_info,
                      kelvin_from_temperature, temperature_msg)
from .stamps import (clock_from_seconds, make_header, nanoseconds_from_time, seconds_from_time,
                     time_from_nanoseconds, time_from_seconds, to_time)

__all__ = [
    "DEFAULT_KEYS", "ERROR", "OK", "STALE", "WARN", "diagnostics_from_statistics",
    "diagnostics_to_dict", "check_frame", "pose_from_msg", "pose_stamped", "vector3_stamped",
    "wind_from_msg", "yaw_quaternion", "FIELD_NAMES", "FLAME_DTYPE", "POINT_STEP", "FlameCloud",
    "flame_from_pointcloud", "flame_point_fields", "flame_points_array", "pack_rgb",
    "pointcloud_from_flame", "pointcloud_from_sim", "structured_from_pointcloud", "unpack_rgb",
    "clock_from_seconds", "make_header", "nanoseconds_from_time", "seconds_from_time",
    "time_from_nanoseconds", "time_from_seconds", "to_time", "solid_markers",
    "shape_marker_type_and_scale", "KELVIN_AT_0_CELSIUS",
    "array_from_image", "camera_info_from_camera", "camera_info_msg", "heat_flux_msg",
    "image_msg", "intrinsics_from_camera_info", "kelvin_from_temperature", "temperature_msg",
]
