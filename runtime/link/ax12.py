"""The AX-12A servo's position ticks and status error bits (Dynamixel Protocol 1.0): the real bus
(runtime/flight/servos.py), the fly configuration's error_mask and the SITL vehicle (runtime/sitl)
read them alike.
"""
from __future__ import annotations

import math

__all__ = ["TICKS_MAX", "RAD_PER_TICK", "ERROR_BITS", "ERROR_FLAG", "MODEL_AX12A", "ADDR_MODEL", "ADDR_ID",
           "ADDR_TORQUE_ENABLE", "ADDR_GOAL_POSITION", "ADDR_MOVING_SPEED", "ADDR_PRESENT_POSITION"]

#: The largest goal/present position tick (10 bits).
TICKS_MAX = 1023
#: One AX-12A tick (rad): 300 deg over 1024 ticks, 512 at the centre (150 deg).
RAD_PER_TICK = math.radians(300.0 / 1024.0)
#: Protocol 1.0 status error byte, bit -> name (ROBOTIS e-manual).
ERROR_BITS = {0: "input voltage", 1: "angle limit", 2: "overheating", 3: "range",
              4: "checksum", 5: "overload", 6: "instruction"}
#: The same bits as flags of the error byte: name -> 1 << bit.
ERROR_FLAG = {name: 1 << bit for bit, name in ERROR_BITS.items()}

#: The model number an AX-12A reports at ADDR_MODEL.
MODEL_AX12A = 12
#: Control table addresses (ROBOTIS e-manual): model number (2 bytes), id, torque enable,
#: goal position (2), moving speed (2), present position (2).
ADDR_MODEL, ADDR_ID, ADDR_TORQUE_ENABLE = 0, 3, 24
ADDR_GOAL_POSITION, ADDR_MOVING_SPEED, ADDR_PRESENT_POSITION = 30, 32, 36
