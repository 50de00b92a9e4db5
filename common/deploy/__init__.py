"""Running across hosts: the hosts file, certificates, and the router's access control."""
