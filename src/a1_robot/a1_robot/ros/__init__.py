"""rclpy adapters shared by the nodes: QoS objects, topic endpoints, node lifecycle, parameters."""
