# One run across machines. `zenzero launch CONFIG --role head --hosts deploy/hosts.yaml` on the head,
# `zenzero launch CONFIG --role worker --hosts deploy/hosts.yaml` on each worker (its hostname picks its
# entry; or --host NAME). Make the certificates first: `python deploy/make_certs.py --hosts deploy/hosts.yaml`,
# then copy certs/<name>/ onto each host (docs/running.md).
head:
  name: head            # the head's name in certificates and ids
  address: 10.0.0.1     # the address every host reaches the head's router at (named in its certificate)
  port: 7447
  collectors: 0         # collectors on the head too (usually none: its cores train)
workers:
  - name: worker-1      # a worker's hostname (or pass --host NAME); its collectors are worker-1-0, worker-1-1, ...
    collectors: 4       # about one per core
  - name: worker-2
    collectors: 4
monitors: [laptop]      # monitor credentials to make: `zenzero monitor --connect tls/10.0.0.1:7447 --certs certs/laptop`
security:
  tls: true             # mutual TLS on every link and the router's access control (deny by default)
  certs: ../certs       # where make_certs.py writes, relative to this file
