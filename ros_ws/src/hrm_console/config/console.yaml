# Parameters of the operator console node (/operator_console). The console is a command-line
# client: its behaviour is set by its arguments (console --help); the node itself only needs the
# simulated clock when the graph runs on one:
#   ros2 run hrm_console console run SCENARIO.yaml --ros-args --params-file <this file>
/**:
  ros__parameters:
    use_sim_time: true
