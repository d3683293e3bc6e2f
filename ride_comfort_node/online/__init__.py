"""The ROS-free online chain: parameters (`params`), input policy (`policy`), speed/acceleration
fusion (`fusion`), the estimator built from parameters (`engine`), the pipeline that chains
them (`pipeline`) and the diagnostics content (`diagnostics`)."""
