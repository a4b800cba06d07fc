"""The `rclang` command line."""
