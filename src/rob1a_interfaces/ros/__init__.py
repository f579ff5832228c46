"""rclpy-side helpers shared by the thin node wrappers: QoS, parameters and main()."""
