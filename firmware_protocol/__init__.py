"""The iRobot Open Interface (Create 1 OI v2, Create 2 / Roomba 600 OI) as data and a pure codec."""
