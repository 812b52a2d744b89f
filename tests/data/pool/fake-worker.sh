#!/bin/sh
# fake-worker.sh: a deliberately misbehaving worker for tests/test_pool.c (a test fixture, not a
# model of adapters/worker.c). It speaks the line protocol just enough: each request's "op"
# picks a behaviour; "echo" answers properly. Arguments (--timeout-ms ...) are ignored.
# FAKE_WORKER_STARTUP=exit makes it die before reading anything.
# Like a real worker (adapters/PROTOCOL.md), it makes its own process group first, so that the
# pool's kill of the group reaches the sleeps it leaves behind.
[ -n "${FAKE_WORKER_GROUP:-}" ] ||
    FAKE_WORKER_GROUP=1 exec perl -e 'setpgrp(0, 0); exec @ARGV or die "exec: $!"' "$0" "$@"
[ "${FAKE_WORKER_STARTUP:-}" = exit ] && { echo "fake-worker: refusing to start" >&2; exit 7; }
while IFS= read -r line; do
    id=$(printf '%s\n' "$line" | sed -n 's/.*"id":\([0-9]*\).*/\1/p')
    op=$(printf '%s\n' "$line" | sed -n 's/.*"op":"\([a-z-]*\)".*/\1/p')
    case "$op" in
    echo)      echo "fake-worker: answering $id" >&2
               printf '{"id":%s,"status":"ok","echo":"%s"}\n' "$id" "$op" ;;
    fail)      printf '{"id":%s,"status":"failed","reason":"bad geometry: line 3"}\n' "$id" ;;
    slow)      t0=$(date +%s%N); sleep 2; t1=$(date +%s%N)
               printf '{"id":%s,"status":"ok","t0":%s,"t1":%s}\n' "$id" "$t0" "$t1" ;;
    sleep)     sleep 30; printf '{"id":%s,"status":"ok"}\n' "$id" ;;
    hang)      sleep 1000 ;;
    hang-hard) trap '' TERM; sleep 1000 ;;
    garbage)   echo 'this is not json' ;;
    not-object) echo '[1,2,3]' ;;
    wrong-id)  printf '{"id":%s,"status":"ok"}\n' "$((id + 1000))" ;;
    no-status) printf '{"id":%s}\n' "$id" ;;
    long-line) head -c 300000 /dev/zero | tr '\0' 'x'; echo ;;
    exit)      echo "fake-worker: giving up" >&2; exit 3 ;;
    segv)      kill -SEGV $$ ;;
    abort)     kill -ABRT $$ ;;
    answer-then-exit) printf '{"id":%s,"status":"ok"}\n' "$id"; exit 0 ;;
    chunked)   printf '{"id":'; sleep 0.1; printf '%s,"stat' "$id"; sleep 0.1; printf 'us":"ok"}\n' ;;
    twice)     printf '{"id":%s,"status":"ok"}\n' "$id"; sleep 0.1
               printf '{"id":%s,"status":"ok"}\n' "$id" ;;
    launched)  printf '{"id":%s,"status":"ok","launched":"%s"}\n' "$id" "${FAKE_LAUNCHED:-}" ;;
    fork-orphan) sleep 1000 & printf '{"id":%s,"status":"ok","child":%s}\n' "$id" "$!" ;;
    *)         printf '{"id":%s,"status":"failed","reason":"unknown op"}\n' "$id" ;;
    esac
done
