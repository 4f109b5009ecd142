# Sourced with the ROS 2 peer's folder (PEER) as its argument: the environment in which feel's
# rcl rig (`--features rcl`) builds and runs against that peer's ROS 2 wheels over Fast DDS.
# r2r's build needs ROS_DISTRO (r2r 0.9.7 does not know "kilted"), the message packages to
# generate, and a librmw_implementation.so to link (r2r's build script links it too), which the
# wheels lack (their rcl links Fast DDS directly): a link to Fast DDS's under that name, on the
# linker's LIBRARY_PATH (RUSTFLAGS would rebuild every crate). At run time the wheels' type
# support needs libpython's symbols: FEEL_RCL_PRELOAD, for LD_PRELOAD.
PEER=$1
V=$PEER/venv
. "$V/bin/activate"
export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1 AMENT_PREFIX_PATH=$V ROS_DISTRO=rolling
export IDL_PACKAGE_FILTER="std_msgs;sensor_msgs;builtin_interfaces;geometry_msgs;rcl_interfaces;action_msgs;unique_identifier_msgs;rosgraph_msgs;service_msgs;type_description_interfaces"
LD_LIBRARY_PATH=$V/lib:$(ls -d "$V"/lib/python3*/site-packages/ros_*.libs | tr '\n' ':')
export LD_LIBRARY_PATH
mkdir -p "$PEER/r2r-shim"
ln -sf "$V/lib/librmw_fastrtps_cpp.so" "$PEER/r2r-shim/librmw_implementation.so"
export LIBRARY_PATH=$PEER/r2r-shim${LIBRARY_PATH:+:$LIBRARY_PATH}
FEEL_RCL_PRELOAD=$(python3 -c 'import sysconfig as s; print(s.get_config_var("LIBDIR") + "/" + s.get_config_var("INSTSONAME"))')
export FEEL_RCL_PRELOAD
