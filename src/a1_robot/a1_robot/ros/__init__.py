"""rclpy adapters shared by the nodes: QoS objects, node lifecycle, message conversions."""
