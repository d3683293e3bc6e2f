"""The ROS-free online chain: parameters (`params`), input policy (`policy`), the mixed-clock check
(`clocks`), speed/acceleration fusion (`fusion`), the estimator built from parameters (`engine`),
the pipeline that chains them (`pipeline`) and its form over a whole recorded stream (`batch`),
and the diagnostics content (`diagnostics`)."""
