# Parameters of the operator console node (/operator_console). The console is a
# command-line client: its behaviour is set by its arguments (console --help); the node
# itself only needs the simulated clock when the graph runs on one:
#   ros2 run hrm_console console run SCENARIO.yaml --ros-args --params-file <this file>
# Generated from hrm_console.parameters (tools/parameter_yaml).
/**:
  ros__parameters:
    use_sim_time: true
    # period of HEARTBEAT to the notebook while `console run` follows its task [s, sim time with
    # use_sim_time]; 0: none (no deadman) (0 .. 10, read-only)
    heartbeat_period_s: 0.25
    # fault injection: fraction of incoming UDP datagrams lost (0 = none); settable at run time (0
    # .. 1)
    link_fault_loss: 0.0
    # fault injection: fraction of incoming UDP datagrams delivered twice (0 = none); settable at
    # run time (0 .. 1)
    link_fault_duplicate: 0.0
    # fault injection: fraction of incoming UDP datagrams overtaken by the next one (0 = none);
    # settable at run time (0 .. 0.5)
    link_fault_reorder: 0.0
    # fault injection: fraction of incoming UDP datagrams corrupted by 1-3 bit flips (0 = none);
    # settable at run time (0 .. 1)
    link_fault_corrupt: 0.0
    # fault injection: seed of the draws (the same run, the same faults) (0 .. 2.14748e+09)
    link_fault_seed: 0
    # fault injection: incoming UDP topics the faults apply to; [''] = all of this node's
    # (/hrm/udp/notebook_to_console)
    link_fault_links: ['']
