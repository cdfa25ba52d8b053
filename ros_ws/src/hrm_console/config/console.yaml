# Parameters of the operator console node (/operator_console). The console is a command-line
# client: its behaviour is set by its arguments (console --help); the node itself only needs the
# simulated clock when the graph runs on one:
#   ros2 run hrm_console console run SCENARIO.yaml --ros-args --params-file <this file>
/**:
  ros__parameters:
    use_sim_time: true
    heartbeat_period_s: 0.25      # `console run`: HEARTBEAT to the notebook's deadman (0: none)
    # UDP link fault injection on the incoming link (hrm_msgs_py.link_faults_node), each
    # settable at run time: ros2 param set /operator_console link_fault_loss 0.2
    link_fault_loss: 0.0          # fraction of incoming datagrams lost
    link_fault_duplicate: 0.0     # ... delivered twice
    link_fault_reorder: 0.0       # ... overtaken by the next one (at most 0.5)
    link_fault_corrupt: 0.0       # ... with 1-3 bits flipped (the CRC check must refuse them)
    link_fault_seed: 0            # seed of the draws (the same run, the same faults)
    link_fault_links: ['']        # incoming UDP topics they apply to; [''] = all:
    #   /hrm/udp/notebook_to_console
