"""Application layer of the rig's links: what every 1553B message and UDP payload carries.

Each layout is written once, as a field table (fields.py); one module per link:

    states.py      enums and fault bits shared by the links
    joint_codec.py joint angle and velocity in two 1553B data words
    fields.py      the field-table machinery: wire types, checks, words and bytes
    buses.py       which message a 1553B transfer carries (bus, subaddress)
    joint_bus.py   central controller <-> joint controllers
    ground_bus.py  ground inspection <-> central controller
    udp.py         UDP payloads and their type codes (framing: udp_link)
"""

# Defining the bus messages registers them with buses.BusMessage: whichever protocol module is
# imported first, decode_bus_message then knows both buses.
from hrm_msgs_py.protocol import ground_bus, joint_bus  # noqa: F401
