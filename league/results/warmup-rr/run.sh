#!/usr/bin/env bash
# The issue-14 demonstration: league serve + 2 actors, one actor SIGKILLed,
# the server SIGKILLed and restarted; every bout once at the end. Needs a
# release build with --features mujoco and the warmup runs in runs/w4/*
# (models/README.md has their command).
set -u
cd "$(dirname "$0")/../../.."
B=${STRIKER:-target/release/striker}
R=${RUN:-runs/league}
DB=$R/warmup.db
M=league/tournaments/warmup-rr.toml
EP=tcp/127.0.0.1:7461
count() { python3 -c "import sqlite3;print(sqlite3.connect('file:$DB?mode=ro',uri=True).execute('select count(*) from bouts').fetchone()[0])" 2>/dev/null || echo 0; }
log() { echo "$(date +%T) $*" >> $R/events.log; }
mkdir -p $R; rm -f $DB $DB-wal $DB-shm $R/events.log
for v in latent latent-no-amp raw raw-amp; do $B league add --db $DB $v --run runs/w4/$v >> $R/events.log; done
$B league add --db $DB standing --scripted standing >> $R/events.log
$B league add --db $DB boxer --scripted clip:guard,jab,cross,hook,uppercut,slip >> $R/events.log
T0=$(date +%s)
log "start"
serve() { nohup nice $B league serve --db $DB --tournament $M --listen $EP --http 127.0.0.1:8461 --report-dir $R/report --exit-when-done > $R/$1.out 2> $R/$1.err & echo $!; }
actor() { nohup nice $B league actor --connect $EP --name $1 > $R/$1.out 2> $R/$1.err & echo $!; }
S=$(serve server-1); log "server-1 pid $S"
A0=$(actor actor-0); A1=$(actor actor-1); log "actors $A0 $A1"
until [ "$(count)" -ge 1500 ]; do sleep 5; done
kill -9 $A1; log "SIGKILL actor-1 at $(count) bouts"
sleep 20
A2=$(actor actor-2); log "actor-2 pid $A2 at $(count) bouts"
until [ "$(count)" -ge 3500 ]; do sleep 5; done
kill -9 $S; log "SIGKILL server-1 at $(count) bouts"
sleep 15
S=$(serve server-2); log "server-2 pid $S at $(count) bouts"
# (Not `kill -0`: an exited server can linger as a zombie where PID 1 does not reap.)
until grep -q "complete" $R/server-2.out 2>/dev/null; do sleep 5; done
log "server-2 exited at $(count) bouts; wall $(( $(date +%s) - T0 )) s"
sleep 3
kill $A0 $A2 2>/dev/null
log "done"
