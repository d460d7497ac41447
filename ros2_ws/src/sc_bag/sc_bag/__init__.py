"""Recording of runs to rosbag2-layout MCAP bags, replay and analysis."""
