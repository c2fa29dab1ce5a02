"""ROS 2 nodes of npc_ga: thin layers of rclpy over the ga, sim and record libraries."""
