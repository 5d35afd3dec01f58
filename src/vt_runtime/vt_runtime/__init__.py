"""The Visible Touch node seam: NodeContext, its rclpy adapter, a deterministic in-process executor, graph files and MCAP record/replay."""
