# odometry module: sources are added here as the module is implemented.
