"""Who may do what: the message guard, its checks, uploads, refusals and the classroom's roles."""
