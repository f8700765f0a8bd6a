# An existing Ray cluster (pip install -e ".[ray]" on every node, the project
# checked out at the same path): start it with `ray start --head` on the head
# node and `ray start --address=HEAD:6379` on the others, then run the sweep on
# the head node with hydra/launcher=ray_cluster. Each job is a Ray task of one
# CPU; the run directories are written by the node that ran the job, so the
# sweep directory must be on a file system every node shares.
defaults:
  - ray

ray:
  init:
    address: auto   # the cluster this node belongs to
  remote:
    num_cpus: 1
