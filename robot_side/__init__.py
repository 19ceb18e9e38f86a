"""The robot side: plant (Pinocchio), gravity compensation, robot wave end."""
